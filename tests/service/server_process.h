// Runs a real prserver binary on a loopback port picked by the OS, with its
// own SQLite file, for integration tests.
#ifndef POLICY_REUSE_TESTS_SERVICE_SERVER_PROCESS_H_
#define POLICY_REUSE_TESTS_SERVICE_SERVER_PROCESS_H_

#include <sys/types.h>

#include <memory>
#include <string>
#include <vector>

#include "grpcpp/grpcpp.h"
#include "policyreuse/v1/policy_reuse.grpc.pb.h"

namespace policy_reuse::testing {

// The prserver binary the tests run: the one built with them, or the one
// named by $PRSERVER_UNDER_TEST (to run the tests against another build,
// e.g. to see which of them an older server fails).
std::string PrserverPath();

class ServerProcess {
 public:
  // `db_path` persists across Start/Stop so restarts can be tested.
  explicit ServerProcess(std::string db_path, std::vector<std::string> extra_flags = {})
      : db_path_(std::move(db_path)), extra_flags_(std::move(extra_flags)) {}
  ~ServerProcess();

  // Starts the server and waits until it answers; aborts the test on failure.
  void Start();
  // SIGTERM and wait; returns the exit status.
  int Stop();
  // SIGKILL: a crash.
  void Kill();

  std::string address() const { return "127.0.0.1:" + std::to_string(port_); }
  std::unique_ptr<policyreuse::v1::PolicyReuse::Stub> NewStub() const;
  std::shared_ptr<grpc::Channel> channel() const { return channel_; }
  pid_t pid() const { return pid_; }

 private:
  std::string db_path_;
  std::vector<std::string> extra_flags_;
  pid_t pid_ = -1;
  int port_ = 0;
  std::shared_ptr<grpc::Channel> channel_;
};

// A fresh temporary directory, removed at destruction.
class TempDir {
 public:
  TempDir();
  ~TempDir();
  const std::string& path() const { return path_; }

 private:
  std::string path_;
};

}  // namespace policy_reuse::testing

#endif  // POLICY_REUSE_TESTS_SERVICE_SERVER_PROCESS_H_
