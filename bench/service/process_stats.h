// The end-to-end benchmark's server, and counters of the CPU time, threads
// and memory it and the rest of the machine use.
#ifndef POLICY_REUSE_BENCH_SERVICE_PROCESS_STATS_H_
#define POLICY_REUSE_BENCH_SERVICE_PROCESS_STATS_H_

#include <sys/types.h>

#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "grpcpp/grpcpp.h"
#include "policyreuse/v1/policy_reuse.grpc.pb.h"
#include "tests/support/prserver_process.h"
#include "tests/support/thread_stats.h"

namespace policy_reuse::bench {

// A prserver for the benchmark (tests/support/prserver_process.h): its
// database and log (stdout and stderr) in a temporary directory of its own.
using BenchServer = testing::PrserverProcess;
testing::PrserverOptions BenchServerOptions(std::string binary, std::vector<std::string> flags);

// A stub on a channel of its own (its own TCP connection, a 64 MiB receive
// limit), as a separate client machine would have; null when it cannot
// connect.
std::unique_ptr<policyreuse::v1::PolicyReuse::Stub> OwnStub(const BenchServer& server);

// CPU seconds used so far: by one process (user + system, all threads) and
// by the whole machine (every core's busy time, from /proc/stat).
struct CpuSample {
  double server = 0;
  double self = 0;
  double machine = 0;
  double machine_nice = 0;  // Of `machine`, the time of processes with a positive nice.
};
CpuSample SampleCpu(pid_t server);

// The CPU each party used between two samples; `other` is the rest of the
// machine (other developers' builds, the kernel's own threads).
struct CpuUse {
  double server = 0;
  double client = 0;
  double other = 0;
  double other_nice = 0;  // Of `other`: niced processes (nobody here runs niced).
};
CpuUse CpuBetween(const CpuSample& before, const CpuSample& after);

// Each thread's name, nice value and scheduler times.
using ThreadTimes = testing::ThreadStat;
inline std::map<int, ThreadTimes> SampleThreads(pid_t pid) { return testing::ReadThreadStats(pid); }

// The thread named `name` that ran the most between two samples, and its
// times over that span; nullopt when there is none.
std::optional<ThreadTimes> BusiestThread(const std::map<int, ThreadTimes>& before,
                                         const std::map<int, ThreadTimes>& after,
                                         const std::string& name);

// Peak resident set of a process, MB (VmHWM), or -1.
double PeakRssMb(pid_t pid);

// "peak RSS 54 MB, 18 threads": a process's peak resident set and how many
// threads it has now (/proc/<pid>/status), for the end of a scenario.
std::string Footprint(pid_t pid);

// The 1-minute load average.
double LoadAverage();

}  // namespace policy_reuse::bench

#endif  // POLICY_REUSE_BENCH_SERVICE_PROCESS_STATS_H_
