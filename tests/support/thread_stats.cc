#include "tests/support/thread_stats.h"

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <sstream>
#include <system_error>

namespace policy_reuse::testing {
namespace {

std::string TaskDir(pid_t pid) { return "/proc/" + std::to_string(pid) + "/task"; }

// Field 19 of a stat line. The name (field 2) is in parentheses and may hold
// spaces, so fields are counted from the last ')'.
std::optional<int> NiceOf(const std::string& stat) {
  const size_t close = stat.rfind(')');
  if (close == std::string::npos) return std::nullopt;
  std::istringstream fields(stat.substr(close + 1));
  std::string field;
  for (int i = 3; fields >> field; ++i) {  // Field 3 (state) is the first after ')'.
    if (i == 19) return std::atoi(field.c_str());
  }
  return std::nullopt;
}

}  // namespace

std::optional<ThreadStat> ReadThreadStat(pid_t pid, pid_t tid) {
  const std::filesystem::path dir = TaskDir(pid) + "/" + std::to_string(tid);
  std::ifstream stat_file(dir / "stat");
  const std::string stat((std::istreambuf_iterator<char>(stat_file)),
                         std::istreambuf_iterator<char>());
  const std::optional<int> nice = NiceOf(stat);
  std::ifstream sched(dir / "schedstat");
  double run_ns = 0, wait_ns = 0;
  if (!nice.has_value() || !(sched >> run_ns >> wait_ns)) return std::nullopt;
  ThreadStat t;
  std::ifstream comm(dir / "comm");
  std::getline(comm, t.name);
  t.nice = *nice;
  t.on_cpu = run_ns * 1e-9;
  t.waiting = wait_ns * 1e-9;
  return t;
}

std::map<pid_t, ThreadStat> ReadThreadStats(pid_t pid) {
  std::map<pid_t, ThreadStat> threads;
  std::error_code ec;
  for (const auto& entry : std::filesystem::directory_iterator(TaskDir(pid), ec)) {
    const pid_t tid = std::atoi(entry.path().filename().c_str());
    if (auto t = ReadThreadStat(pid, tid); t.has_value()) threads[tid] = *std::move(t);
  }
  return threads;
}

}  // namespace policy_reuse::testing
