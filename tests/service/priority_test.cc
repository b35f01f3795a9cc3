// The three tiers of thread priority (server/thread_priority.h), seen from
// outside: the thread running a job has the --worker_nice value.
#include <algorithm>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>

#include "gtest/gtest.h"
#include "tests/service/test_util.h"

namespace policy_reuse::testing {
namespace {

struct ThreadStat {
  double cpu_ticks = 0;
  int nice = 0;
};

// utime + stime and nice of one thread, from /proc/<pid>/task/<tid>/stat.
ThreadStat ReadThreadStat(const std::filesystem::path& stat_file) {
  std::ifstream in(stat_file);
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  ThreadStat out;
  const size_t close = text.rfind(')');
  if (close == std::string::npos) return out;
  std::istringstream fields(text.substr(close + 2));
  std::string field;
  // Field 3 (state) is the first after ')'; utime 14, stime 15, nice 19.
  for (int i = 3; i <= 19 && fields >> field; ++i) {
    if (i == 14 || i == 15) out.cpu_ticks += std::stod(field);
    if (i == 19) out.nice = std::stoi(field);
  }
  return out;
}

// The nice value the server started with: its main thread's.
int NiceOfMainThread(pid_t pid) {
  return ReadThreadStat("/proc/" + std::to_string(pid) + "/task/" + std::to_string(pid) + "/stat")
      .nice;
}

// The server's busiest thread but the main one (which opened the store):
// the one running the job.
ThreadStat BusiestWorker(pid_t pid) {
  ThreadStat busiest;
  const std::string main_task = std::to_string(pid);
  for (const auto& task :
       std::filesystem::directory_iterator("/proc/" + std::to_string(pid) + "/task")) {
    if (task.path().filename() == main_task) continue;
    const ThreadStat s = ReadThreadStat(task.path() / "stat");
    if (s.cpu_ticks > busiest.cpu_ticks) busiest = s;
  }
  return busiest;
}

struct Nices {
  int server = 0;  // The process's, as started (the test's own, when run under `nice`).
  int job = 0;
};

Nices NicesWith(const std::vector<std::string>& flags) {
  TempDir dir;
  std::vector<std::string> all = {"--workers=1"};
  all.insert(all.end(), flags.begin(), flags.end());
  ServerProcess server(dir.path() + "/library.db", all);
  server.Start();
  auto stub = server.NewStub();
  const pb::Job job = Submit(*stub, SlowOfficeSpec());
  WaitForState(*stub, job.name(), pb::JOB_STATE_RUNNING);
  // Until the job's thread has run for 50 ms of CPU (a niced worker on a
  // busy machine may take a while), at most 20 s.
  ThreadStat worker;
  for (int i = 0; i < 200 && worker.cpu_ticks < 5; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    worker = BusiestWorker(server.pid());
  }
  EXPECT_GE(worker.cpu_ticks, 5) << "the job's thread hardly ran";
  return {NiceOfMainThread(server.pid()), worker.nice};
}

// A worker raises its nice value to --worker_nice, never lowers it: under a
// niced test run the server starts higher, and stays there.
TEST(PriorityTest, JobsRunBelowTheThreadsThatAnswerCalls) {
  for (const auto& [flags, worker_nice] :
       {std::pair{std::vector<std::string>{}, 5},
        std::pair{std::vector<std::string>{"--worker_nice=0"}, 0},
        std::pair{std::vector<std::string>{"--worker_nice=12"}, 12}}) {
    const Nices nices = NicesWith(flags);
    EXPECT_EQ(nices.job, std::max(nices.server, worker_nice)) << "--worker_nice=" << worker_nice;
  }
}

}  // namespace
}  // namespace policy_reuse::testing
