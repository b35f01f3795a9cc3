// A real prserver process on a loopback port picked by the OS, for the
// integration tests and the end-to-end benchmark alike.
//
// Not thread-safe: one thread starts and stops it; channels and stubs it
// hands out may be used from any thread.
#ifndef POLICY_REUSE_TESTS_SUPPORT_PRSERVER_PROCESS_H_
#define POLICY_REUSE_TESTS_SUPPORT_PRSERVER_PROCESS_H_

#include <sys/types.h>

#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/time/time.h"
#include "grpcpp/grpcpp.h"
#include "policyreuse/v1/policy_reuse.grpc.pb.h"
#include "tests/support/temp_dir.h"

namespace policy_reuse::testing {

// The prserver binary built with the tests, or the one named by
// $PRSERVER_UNDER_TEST (to run the tests against another build, e.g. to see
// which of them an older server fails).
std::string PrserverPath();

// "exited with status 1", "was killed by signal 9", ...
std::string DescribeWaitStatus(int status);

// How a prserver run that should stop by itself (a refused start) ended.
struct PrserverExit {
  // The wait status; -1 when it had not exited within the timeout (it is
  // then killed).
  int status = -1;
  std::string stderr_text;
  // The exit code, or -1 when it did not exit normally.
  int exit_code() const;
};
// Runs `binary` (PrserverPath() by default) with `flags` until it exits,
// its stderr going to `stderr_path`, killing it after `timeout`.
PrserverExit RunPrserverToExit(const std::vector<std::string>& flags,
                               const std::string& stderr_path,
                               absl::Duration timeout = absl::Seconds(20),
                               const std::string& binary = PrserverPath());

struct PrserverOptions {
  std::string binary = PrserverPath();
  // The database; it persists across Start/Stop so that restarts can be
  // tested. Empty: "library.db" in a temporary directory of the process's
  // own, removed with it.
  std::string db_path;
  // Appended to --listen, --db, --port_file and --log_level=warning, so they
  // may override them.
  std::vector<std::string> flags;
  // Send the server's stdout and stderr to log_path() instead of ours.
  bool log_to_file = false;
};

class PrserverProcess {
 public:
  explicit PrserverProcess(PrserverOptions options);
  // Kills the server (SIGKILL) if it still runs.
  ~PrserverProcess();
  PrserverProcess(const PrserverProcess&) = delete;
  PrserverProcess& operator=(const PrserverProcess&) = delete;

  // Starts the server and waits until it wrote its port and accepts a
  // connection. An error (with the log's tail, if logged to a file) when it
  // exits early or does not start within `timeout`.
  absl::Status Start(absl::Duration timeout = absl::Seconds(20));
  // SIGTERM, then SIGKILL after `grace`. Returns the wait status, -1 when
  // it was not running.
  int Stop(absl::Duration grace = absl::InfiniteDuration());
  // SIGKILL: a crash.
  void Kill();
  // The wait status, when the server has ended by itself since Start; it is
  // then reaped.
  std::optional<int> EndedByItself();
  bool running() const { return pid_ > 0; }

  std::string address() const { return "127.0.0.1:" + std::to_string(port_); }
  pid_t pid() const { return pid_; }
  const std::string& db_path() const { return db_path_; }
  std::string log_path() const { return db_path_ + ".log"; }
  // The last bytes of the server's log file, for error messages.
  std::string LogTail(size_t bytes = 2000) const;

  // The channel made by Start, with gRPC's default arguments, shared.
  std::shared_ptr<grpc::Channel> channel() const { return channel_; }
  std::unique_ptr<policyreuse::v1::PolicyReuse::Stub> NewStub() const;
  // A channel with its own TCP connection (no subchannel sharing) and a
  // 64 MiB receive limit, connected; null when it cannot connect within 10 s.
  std::shared_ptr<grpc::Channel> NewChannel() const;
  // Drops Start's channel, whose idle connection would hold up a graceful
  // stop until its grace period ends.
  void DropChannel() { channel_.reset(); }

 private:
  const PrserverOptions options_;
  std::optional<TempDir> own_dir_;  // When options_.db_path is empty.
  std::string db_path_;  // Set once, by the constructor.
  pid_t pid_ = -1;
  int port_ = 0;
  std::shared_ptr<grpc::Channel> channel_;
};

}  // namespace policy_reuse::testing

#endif  // POLICY_REUSE_TESTS_SUPPORT_PRSERVER_PROCESS_H_
