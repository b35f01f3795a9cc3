// The integration tests' prserver: tests/support/prserver_process.h with
// GoogleTest's checks around it. Start fails the test when the server does
// not come up; at the end of the test, a server that ended by itself (a
// crash, a sanitizer report) fails it too.
#ifndef POLICY_REUSE_TESTS_SERVICE_SERVER_PROCESS_H_
#define POLICY_REUSE_TESTS_SERVICE_SERVER_PROCESS_H_

#include <memory>
#include <string>
#include <vector>

#include "tests/support/prserver_process.h"
#include "tests/support/temp_dir.h"

namespace policy_reuse::testing {

class ServerProcess {
 public:
  // `db_path` persists across Start/Stop so restarts can be tested.
  explicit ServerProcess(std::string db_path, std::vector<std::string> extra_flags = {})
      : process_({.db_path = std::move(db_path), .flags = std::move(extra_flags)}) {}
  ~ServerProcess();

  // Starts the server and waits until it answers; fails the test otherwise
  // (use with ASSERT_NO_FATAL_FAILURE, or as the last step).
  void Start();
  // SIGTERM and wait; returns the wait status.
  int Stop() { return process_.Stop(); }
  // SIGKILL: a crash.
  void Kill() { process_.Kill(); }

  std::string address() const { return process_.address(); }
  std::unique_ptr<policyreuse::v1::PolicyReuse::Stub> NewStub() const { return process_.NewStub(); }
  std::shared_ptr<grpc::Channel> channel() const { return process_.channel(); }
  pid_t pid() const { return process_.pid(); }

 private:
  PrserverProcess process_;
};

}  // namespace policy_reuse::testing

#endif  // POLICY_REUSE_TESTS_SERVICE_SERVER_PROCESS_H_
