#include "tests/service/server_process.h"

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <thread>

#include "gtest/gtest.h"

namespace policy_reuse::testing {

std::string PrserverPath() {
  const char* other = std::getenv("PRSERVER_UNDER_TEST");
  return other != nullptr && *other != '\0' ? other : PRSERVER_PATH;
}

TempDir::TempDir() {
  std::string tmpl = (std::filesystem::temp_directory_path() / "prtest-XXXXXX").string();
  path_ = mkdtemp(tmpl.data());
}

TempDir::~TempDir() {
  std::error_code ec;
  std::filesystem::remove_all(path_, ec);
}

namespace {

std::string DescribeStatus(int status) {
  if (WIFEXITED(status)) return "exited with status " + std::to_string(WEXITSTATUS(status));
  if (WIFSIGNALED(status)) return "was killed by signal " + std::to_string(WTERMSIG(status));
  return "ended with wait status " + std::to_string(status);
}

// deploy/sanitize.sh sets PR_TEST_STOP_SERVER=graceful: then every server
// is stopped with SIGTERM at the end of its test, so that LeakSanitizer's
// exit-time check runs in it too and a report there fails the test.
bool StopGracefullyAtEnd() {
  const char* how = std::getenv("PR_TEST_STOP_SERVER");
  return how != nullptr && std::string(how) == "graceful";
}

}  // namespace

ServerProcess::~ServerProcess() {
  if (pid_ <= 0) return;
  // A server that ended by itself (a crash, or a sanitizer report, which
  // exits non-zero at once) fails the test, whatever the RPCs saw.
  int status = 0;
  if (waitpid(pid_, &status, WNOHANG) == pid_) {
    pid_ = -1;
    ADD_FAILURE() << "prserver " << DescribeStatus(status) << " before the test ended";
    return;
  }
  if (!StopGracefullyAtEnd()) {
    Kill();
    return;
  }
  channel_.reset();  // An idle connection would hold up the graceful stop.
  kill(pid_, SIGTERM);
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  while (waitpid(pid_, &status, WNOHANG) == 0) {
    if (std::chrono::steady_clock::now() > deadline) {
      ADD_FAILURE() << "prserver did not stop within 60 s of SIGTERM";
      Kill();
      return;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  pid_ = -1;
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0)
      << "prserver " << DescribeStatus(status) << " on SIGTERM at the end of the test";
}

void ServerProcess::Start() {
  const std::string port_file = db_path_ + ".port";
  std::filesystem::remove(port_file);
  port_ = 0;
  std::vector<std::string> args = {PrserverPath(), "--listen=127.0.0.1:0", "--db=" + db_path_,
                                   "--port_file=" + port_file, "--log_level=warning"};
  args.insert(args.end(), extra_flags_.begin(), extra_flags_.end());
  pid_ = fork();
  ASSERT_GE(pid_, 0);
  if (pid_ == 0) {
    std::vector<char*> argv;
    for (auto& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    execv(argv[0], argv.data());
    _exit(127);
  }
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(20);
  while (port_ == 0) {
    ASSERT_LT(std::chrono::steady_clock::now(), deadline) << "prserver did not start";
    int status = 0;
    ASSERT_EQ(waitpid(pid_, &status, WNOHANG), 0) << "prserver exited early";
    std::ifstream in(port_file);
    if (!(in >> port_)) port_ = 0;
    if (port_ == 0) std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  channel_ = grpc::CreateChannel(address(), grpc::InsecureChannelCredentials());
  ASSERT_TRUE(
      channel_->WaitForConnected(std::chrono::system_clock::now() + std::chrono::seconds(10)));
}

int ServerProcess::Stop() {
  if (pid_ <= 0) return -1;
  kill(pid_, SIGTERM);
  int status = 0;
  waitpid(pid_, &status, 0);
  pid_ = -1;
  return status;
}

void ServerProcess::Kill() {
  if (pid_ <= 0) return;
  kill(pid_, SIGKILL);
  int status = 0;
  waitpid(pid_, &status, 0);
  pid_ = -1;
}

std::unique_ptr<policyreuse::v1::PolicyReuse::Stub> ServerProcess::NewStub() const {
  return policyreuse::v1::PolicyReuse::NewStub(channel_);
}

}  // namespace policy_reuse::testing
