// What the kernel says of a process's threads: name, nice value and
// scheduler times, from /proc/<pid>/task/<tid>/{comm,stat,schedstat}.
//
// Linux only. The readers return what they could read at the moment of the
// call; a thread that ends meanwhile is simply absent.
#ifndef POLICY_REUSE_TESTS_SUPPORT_THREAD_STATS_H_
#define POLICY_REUSE_TESTS_SUPPORT_THREAD_STATS_H_

#include <sys/types.h>

#include <map>
#include <optional>
#include <string>

namespace policy_reuse::testing {

struct ThreadStat {
  std::string name;    // comm: the process's name unless the thread set its own.
  int nice = 0;        // The thread's own nice value (field 19 of stat).
  double on_cpu = 0;   // Seconds run on a CPU (schedstat, nanosecond resolution).
  double waiting = 0;  // Seconds runnable but waiting for a CPU.
};

// One thread of `pid`; nullopt when it does not exist (any more).
std::optional<ThreadStat> ReadThreadStat(pid_t pid, pid_t tid);

// Every thread of `pid`, by thread id; empty when the process is gone.
std::map<pid_t, ThreadStat> ReadThreadStats(pid_t pid);

}  // namespace policy_reuse::testing

#endif  // POLICY_REUSE_TESTS_SUPPORT_THREAD_STATS_H_
