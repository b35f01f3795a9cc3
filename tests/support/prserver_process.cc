#include "tests/support/prserver_process.h"

#include <fcntl.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <thread>

#include "absl/strings/str_cat.h"
#include "absl/time/clock.h"

namespace policy_reuse::testing {

std::string PrserverPath() {
  const char* other = std::getenv("PRSERVER_UNDER_TEST");
  return other != nullptr && *other != '\0' ? other : PRSERVER_PATH;
}

std::string DescribeWaitStatus(int status) {
  if (WIFEXITED(status)) return absl::StrCat("exited with status ", WEXITSTATUS(status));
  if (WIFSIGNALED(status)) return absl::StrCat("was killed by signal ", WTERMSIG(status));
  return absl::StrCat("ended with wait status ", status);
}

namespace {

// fork + exec of `args` (args[0] the binary), killed if we die. With
// `output_path`, its stderr (and, with `also_stdout`, its stdout) go to that
// file, appended to. -1 when fork fails.
pid_t Spawn(std::vector<std::string> args, const std::string& output_path, bool also_stdout) {
  const pid_t pid = fork();
  if (pid != 0) return pid;
  // The server must not outlive the test or benchmark, however it ends.
  prctl(PR_SET_PDEATHSIG, SIGKILL);
  if (!output_path.empty()) {
    const int fd = open(output_path.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
    if (fd >= 0) {
      if (also_stdout) dup2(fd, STDOUT_FILENO);
      dup2(fd, STDERR_FILENO);
      close(fd);
    }
  }
  std::vector<char*> argv;
  argv.reserve(args.size() + 1);
  for (auto& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  execv(argv[0], argv.data());
  _exit(127);
}

}  // namespace

int PrserverExit::exit_code() const {
  return status != -1 && WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

PrserverExit RunPrserverToExit(const std::vector<std::string>& flags,
                               const std::string& stderr_path, absl::Duration timeout,
                               const std::string& binary) {
  std::vector<std::string> args = {binary};
  args.insert(args.end(), flags.begin(), flags.end());
  std::error_code ec;
  std::filesystem::remove(stderr_path, ec);
  const pid_t pid = Spawn(std::move(args), stderr_path, /*also_stdout=*/false);
  PrserverExit result;
  const absl::Time deadline = absl::Now() + timeout;
  int status = 0;
  while (pid > 0 && waitpid(pid, &status, WNOHANG) == 0) {
    if (absl::Now() > deadline) {
      kill(pid, SIGKILL);
      waitpid(pid, &status, 0);
      status = -1;
      break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  result.status = pid > 0 ? status : -1;
  std::ifstream in(stderr_path, std::ios::binary);
  result.stderr_text.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  return result;
}

PrserverProcess::PrserverProcess(PrserverOptions options) : options_(std::move(options)) {
  if (options_.db_path.empty()) {
    own_dir_.emplace();
    db_path_ = own_dir_->path() + "/library.db";
  } else {
    db_path_ = options_.db_path;
  }
}

PrserverProcess::~PrserverProcess() { Kill(); }

absl::Status PrserverProcess::Start(absl::Duration timeout) {
  if (pid_ > 0) return absl::FailedPreconditionError("prserver is already running");
  const std::string port_file = db_path_ + ".port";
  std::error_code ec;
  std::filesystem::remove(port_file, ec);
  port_ = 0;
  std::vector<std::string> args = {options_.binary, "--listen=127.0.0.1:0", "--db=" + db_path_,
                                   "--port_file=" + port_file, "--log_level=warning"};
  args.insert(args.end(), options_.flags.begin(), options_.flags.end());
  pid_ = Spawn(std::move(args), options_.log_to_file ? log_path() : "", /*also_stdout=*/true);
  if (pid_ < 0) return absl::InternalError("fork failed");
  const absl::Time deadline = absl::Now() + timeout;
  while (port_ == 0) {
    if (auto status = EndedByItself()) {
      return absl::InternalError(absl::StrCat(options_.binary, " ", DescribeWaitStatus(*status),
                                              " before it served: ", LogTail()));
    }
    if (absl::Now() > deadline) {
      Kill();
      return absl::DeadlineExceededError(
          absl::StrCat(options_.binary, " wrote no port within ", absl::FormatDuration(timeout)));
    }
    std::ifstream in(port_file);
    if (!(in >> port_)) port_ = 0;
    if (port_ == 0) std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  // Default arguments (a 4 MiB receive limit, as most clients have).
  channel_ = grpc::CreateChannel(address(), grpc::InsecureChannelCredentials());
  if (!channel_->WaitForConnected(std::chrono::system_clock::now() + std::chrono::seconds(10))) {
    channel_.reset();
    Kill();
    return absl::UnavailableError(absl::StrCat("cannot connect to prserver at ", address()));
  }
  return absl::OkStatus();
}

int PrserverProcess::Stop(absl::Duration grace) {
  if (pid_ <= 0) return -1;
  kill(pid_, SIGTERM);
  int status = 0;
  const absl::Time deadline = absl::Now() + grace;
  while (waitpid(pid_, &status, WNOHANG) == 0) {
    if (absl::Now() > deadline) {
      kill(pid_, SIGKILL);
      waitpid(pid_, &status, 0);
      break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  pid_ = -1;
  return status;
}

void PrserverProcess::Kill() {
  if (pid_ <= 0) return;
  kill(pid_, SIGKILL);
  int status = 0;
  waitpid(pid_, &status, 0);
  pid_ = -1;
}

std::optional<int> PrserverProcess::EndedByItself() {
  if (pid_ <= 0) return std::nullopt;
  int status = 0;
  if (waitpid(pid_, &status, WNOHANG) != pid_) return std::nullopt;
  pid_ = -1;
  return status;
}

std::string PrserverProcess::LogTail(size_t bytes) const {
  std::ifstream in(log_path(), std::ios::binary);
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  return text.size() > bytes ? text.substr(text.size() - bytes) : text;
}

std::unique_ptr<policyreuse::v1::PolicyReuse::Stub> PrserverProcess::NewStub() const {
  return policyreuse::v1::PolicyReuse::NewStub(channel_);
}

std::shared_ptr<grpc::Channel> PrserverProcess::NewChannel() const {
  grpc::ChannelArguments args;
  // Every channel gets its own subchannel, hence its own TCP connection.
  args.SetInt(GRPC_ARG_USE_LOCAL_SUBCHANNEL_POOL, 1);
  args.SetMaxReceiveMessageSize(64 << 20);
  auto channel = grpc::CreateCustomChannel(address(), grpc::InsecureChannelCredentials(), args);
  if (!channel->WaitForConnected(std::chrono::system_clock::now() + std::chrono::seconds(10))) {
    return nullptr;
  }
  return channel;
}

}  // namespace policy_reuse::testing
