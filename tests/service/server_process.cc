#include "tests/service/server_process.h"

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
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

ServerProcess::~ServerProcess() {
  if (pid_ > 0) Kill();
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
