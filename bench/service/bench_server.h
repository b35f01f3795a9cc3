// A real prserver process for the end-to-end benchmark: a loopback port
// picked by the OS, a SQLite file in a fresh temporary directory, and
// counters of the CPU time it and the rest of the machine use.
#ifndef POLICY_REUSE_BENCH_SERVICE_BENCH_SERVER_H_
#define POLICY_REUSE_BENCH_SERVICE_BENCH_SERVER_H_

#include <sys/types.h>

#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "grpcpp/grpcpp.h"
#include "policyreuse/v1/policy_reuse.grpc.pb.h"

namespace policy_reuse::bench {

// A fresh temporary directory, removed at destruction.
class TempDir {
 public:
  TempDir();
  ~TempDir();
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  const std::string& path() const { return path_; }

 private:
  std::string path_;
};

class BenchServer {
 public:
  // `extra_flags` are appended to --listen, --port_file, --db and --log_level.
  BenchServer(std::string binary, std::vector<std::string> extra_flags);
  ~BenchServer();  // Stops the server if it still runs.
  BenchServer(const BenchServer&) = delete;
  BenchServer& operator=(const BenchServer&) = delete;

  // Starts the server and waits (at most 20 s) until it accepts a channel.
  // Its stdout and stderr go to log_path().
  absl::Status Start();
  // SIGTERM, then SIGKILL after `grace_seconds`. Returns the wait status.
  int Stop(int grace_seconds = 10);

  std::string address() const { return "127.0.0.1:" + std::to_string(port_); }
  pid_t pid() const { return pid_; }
  std::string log_path() const { return dir_.path() + "/server.log"; }
  // The last bytes of the server's log, for error messages.
  std::string LogTail(size_t bytes = 2000) const;

  // A channel with its own TCP connection (no subchannel sharing), connected.
  std::shared_ptr<grpc::Channel> NewChannel() const;
  std::unique_ptr<policyreuse::v1::PolicyReuse::Stub> NewStub() const;

 private:
  std::string binary_;
  std::vector<std::string> extra_flags_;
  TempDir dir_;
  pid_t pid_ = -1;
  int port_ = 0;
};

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

// Scheduler times of each thread of a process, by thread id, from
// /proc/<pid>/task/<tid>/{comm,schedstat}: seconds on a CPU and seconds
// runnable but waiting for one.
struct ThreadTimes {
  std::string name;
  double on_cpu = 0;
  double waiting = 0;
};
std::map<int, ThreadTimes> SampleThreads(pid_t pid);

// The thread named `name` that ran the most between two samples, and its
// times over that span; nullopt when there is none.
std::optional<ThreadTimes> BusiestThread(const std::map<int, ThreadTimes>& before,
                                         const std::map<int, ThreadTimes>& after,
                                         const std::string& name);

// Peak resident set of a process, MB (VmHWM), or -1.
double PeakRssMb(pid_t pid);

// The 1-minute load average.
double LoadAverage();

}  // namespace policy_reuse::bench

#endif  // POLICY_REUSE_BENCH_SERVICE_BENCH_SERVER_H_
