#include "bench/service/bench_server.h"

#include <fcntl.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <thread>
#include <tuple>

#include "absl/strings/str_cat.h"

namespace policy_reuse::bench {

TempDir::TempDir() {
  std::string tmpl = (std::filesystem::temp_directory_path() / "prbench-XXXXXX").string();
  if (mkdtemp(tmpl.data()) == nullptr) {
    std::perror("mkdtemp");
    std::abort();
  }
  path_ = tmpl;
}

TempDir::~TempDir() {
  std::error_code ec;
  std::filesystem::remove_all(path_, ec);
}

BenchServer::BenchServer(std::string binary, std::vector<std::string> extra_flags)
    : binary_(std::move(binary)), extra_flags_(std::move(extra_flags)) {}

BenchServer::~BenchServer() { Stop(5); }

absl::Status BenchServer::Start() {
  const std::string port_file = dir_.path() + "/port";
  std::vector<std::string> args = {binary_, "--listen=127.0.0.1:0",
                                   "--db=" + dir_.path() + "/bench.db", "--port_file=" + port_file,
                                   "--log_level=warning"};
  args.insert(args.end(), extra_flags_.begin(), extra_flags_.end());
  const std::string log = log_path();
  pid_ = fork();
  if (pid_ < 0) return absl::InternalError("fork failed");
  if (pid_ == 0) {
    // The server must not outlive the benchmark, however it ends.
    prctl(PR_SET_PDEATHSIG, SIGKILL);
    const int fd = open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    if (fd >= 0) {
      dup2(fd, STDOUT_FILENO);
      dup2(fd, STDERR_FILENO);
      close(fd);
    }
    std::vector<char*> argv;
    argv.reserve(args.size() + 1);
    for (auto& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    execv(argv[0], argv.data());
    _exit(127);
  }
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(20);
  while (port_ == 0) {
    int status = 0;
    if (waitpid(pid_, &status, WNOHANG) == pid_) {
      pid_ = -1;
      return absl::InternalError(
          absl::StrCat(binary_, " exited early (status ", status, "): ", LogTail()));
    }
    if (std::chrono::steady_clock::now() > deadline) {
      Stop(1);
      return absl::DeadlineExceededError(absl::StrCat(binary_, " wrote no port in 20 s"));
    }
    std::ifstream in(port_file);
    if (!(in >> port_)) port_ = 0;
    if (port_ == 0) std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  auto channel = NewChannel();
  if (channel == nullptr) {
    Stop(1);
    return absl::UnavailableError(absl::StrCat("cannot connect to ", address()));
  }
  return absl::OkStatus();
}

int BenchServer::Stop(int grace_seconds) {
  if (pid_ <= 0) return -1;
  kill(pid_, SIGTERM);
  int status = 0;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(grace_seconds);
  while (waitpid(pid_, &status, WNOHANG) == 0) {
    if (std::chrono::steady_clock::now() > deadline) {
      kill(pid_, SIGKILL);
      waitpid(pid_, &status, 0);
      break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  pid_ = -1;
  return status;
}

std::string BenchServer::LogTail(size_t bytes) const {
  std::ifstream in(log_path(), std::ios::binary);
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  return text.size() > bytes ? text.substr(text.size() - bytes) : text;
}

std::shared_ptr<grpc::Channel> BenchServer::NewChannel() const {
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

std::unique_ptr<policyreuse::v1::PolicyReuse::Stub> BenchServer::NewStub() const {
  auto channel = NewChannel();
  if (channel == nullptr) return nullptr;
  return policyreuse::v1::PolicyReuse::NewStub(channel);
}

namespace {

double TicksToSeconds(double ticks) { return ticks / static_cast<double>(sysconf(_SC_CLK_TCK)); }

// utime + stime of a process, all threads, in seconds.
double ProcessCpu(pid_t pid) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/stat");
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  // The command name may hold spaces; fields resume after the last ')'.
  const size_t close = text.rfind(')');
  if (close == std::string::npos) return 0;
  std::istringstream fields(text.substr(close + 2));
  std::string field;
  double utime = 0, stime = 0;
  // Field 3 (state) is the first after ')'; utime and stime are 14 and 15.
  for (int i = 3; i <= 15 && fields >> field; ++i) {
    if (i == 14) utime = std::atof(field.c_str());
    if (i == 15) stime = std::atof(field.c_str());
  }
  return TicksToSeconds(utime + stime);
}

// Busy and niced seconds of all cores, from the first line of /proc/stat.
std::pair<double, double> MachineBusy() {
  std::ifstream in("/proc/stat");
  std::string cpu;
  double user = 0, nice = 0, system = 0, idle = 0, iowait = 0, irq = 0, softirq = 0, steal = 0;
  in >> cpu >> user >> nice >> system >> idle >> iowait >> irq >> softirq >> steal;
  return {TicksToSeconds(user + nice + system + irq + softirq), TicksToSeconds(nice)};
}

}  // namespace

CpuSample SampleCpu(pid_t server) {
  CpuSample s;
  s.server = server > 0 ? ProcessCpu(server) : 0;
  rusage self{};
  getrusage(RUSAGE_SELF, &self);
  s.self = self.ru_utime.tv_sec + self.ru_utime.tv_usec * 1e-6 + self.ru_stime.tv_sec +
           self.ru_stime.tv_usec * 1e-6;
  std::tie(s.machine, s.machine_nice) = MachineBusy();
  return s;
}

CpuUse CpuBetween(const CpuSample& before, const CpuSample& after) {
  CpuUse u;
  u.server = after.server - before.server;
  u.client = after.self - before.self;
  u.other = std::max(0.0, (after.machine - before.machine) - u.server - u.client);
  u.other_nice = after.machine_nice - before.machine_nice;
  return u;
}

std::map<int, ThreadTimes> SampleThreads(pid_t pid) {
  std::map<int, ThreadTimes> threads;
  std::error_code ec;
  const std::string dir = "/proc/" + std::to_string(pid) + "/task";
  for (const auto& entry : std::filesystem::directory_iterator(dir, ec)) {
    const int tid = std::atoi(entry.path().filename().c_str());
    ThreadTimes t;
    std::ifstream comm(entry.path() / "comm");
    std::getline(comm, t.name);
    std::ifstream sched(entry.path() / "schedstat");
    double run_ns = 0, wait_ns = 0;
    if (!(sched >> run_ns >> wait_ns)) continue;
    t.on_cpu = run_ns * 1e-9;
    t.waiting = wait_ns * 1e-9;
    threads[tid] = t;
  }
  return threads;
}

std::optional<ThreadTimes> BusiestThread(const std::map<int, ThreadTimes>& before,
                                         const std::map<int, ThreadTimes>& after,
                                         const std::string& name) {
  std::optional<ThreadTimes> best;
  for (const auto& [tid, t] : after) {
    if (t.name != name) continue;
    ThreadTimes d = t;
    if (auto it = before.find(tid); it != before.end()) {
      d.on_cpu -= it->second.on_cpu;
      d.waiting -= it->second.waiting;
    }
    if (!best.has_value() || d.on_cpu > best->on_cpu) best = d;
  }
  return best;
}

double PeakRssMb(pid_t pid) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/status");
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind("VmHWM:", 0) == 0) return std::atof(line.c_str() + 6) / 1024.0;
  }
  return -1;
}

double LoadAverage() {
  std::ifstream in("/proc/loadavg");
  double load = -1;
  in >> load;
  return load;
}

}  // namespace policy_reuse::bench
