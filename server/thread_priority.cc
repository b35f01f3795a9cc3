#include "server/thread_priority.h"

#include <sys/resource.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <cerrno>

namespace policy_reuse::server {

void LowerThisThreadPriority(int nice) {
  thread_local bool lowered = false;
  if (lowered || nice <= 0) return;
  lowered = true;
  // On Linux a thread id names one thread for PRIO_PROCESS.
  const auto tid = static_cast<id_t>(syscall(SYS_gettid));
  errno = 0;
  const int current = getpriority(PRIO_PROCESS, tid);
  if (errno == 0 && current < nice) (void)setpriority(PRIO_PROCESS, tid, nice);
}

}  // namespace policy_reuse::server
