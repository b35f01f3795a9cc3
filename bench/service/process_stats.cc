#include "bench/service/process_stats.h"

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
#include "absl/strings/str_format.h"

namespace policy_reuse::bench {

testing::PrserverOptions BenchServerOptions(std::string binary, std::vector<std::string> flags) {
  testing::PrserverOptions options;
  options.binary = std::move(binary);
  options.flags = std::move(flags);
  options.log_to_file = true;
  return options;
}

std::unique_ptr<policyreuse::v1::PolicyReuse::Stub> OwnStub(const BenchServer& server) {
  auto channel = server.NewChannel();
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

namespace {

// The number after `key` ("VmHWM:", "Threads:") in /proc/<pid>/status, or -1.
double StatusValue(pid_t pid, const std::string& key) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/status");
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind(key, 0) == 0) return std::atof(line.c_str() + key.size());
  }
  return -1;
}

}  // namespace

double PeakRssMb(pid_t pid) {
  const double kb = StatusValue(pid, "VmHWM:");
  return kb < 0 ? -1 : kb / 1024.0;
}

std::string Footprint(pid_t pid) {
  return absl::StrFormat("peak RSS %.0f MB, %.0f threads", PeakRssMb(pid),
                         StatusValue(pid, "Threads:"));
}

double LoadAverage() {
  std::ifstream in("/proc/loadavg");
  double load = -1;
  in >> load;
  return load;
}

}  // namespace policy_reuse::bench
