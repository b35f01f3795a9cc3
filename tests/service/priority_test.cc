// The three tiers of thread priority (server/thread_priority.h), seen from
// outside: the thread running a job has the --worker_nice value.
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

// The nice value of the server's busiest thread: the one running the job.
int NiceOfBusiestThread(pid_t pid) {
  ThreadStat busiest;
  for (const auto& task :
       std::filesystem::directory_iterator("/proc/" + std::to_string(pid) + "/task")) {
    const ThreadStat s = ReadThreadStat(task.path() / "stat");
    if (s.cpu_ticks > busiest.cpu_ticks) busiest = s;
  }
  return busiest.nice;
}

int NiceOfAJobThread(const std::vector<std::string>& flags) {
  TempDir dir;
  std::vector<std::string> all = {"--workers=1"};
  all.insert(all.end(), flags.begin(), flags.end());
  ServerProcess server(dir.path() + "/library.db", all);
  server.Start();
  auto stub = server.NewStub();
  const pb::Job job = Submit(*stub, SlowOfficeSpec());
  WaitForState(*stub, job.name(), pb::JOB_STATE_RUNNING);
  std::this_thread::sleep_for(std::chrono::milliseconds(500));  // Let it take the lead.
  return NiceOfBusiestThread(server.pid());
}

TEST(PriorityTest, JobsRunBelowTheThreadsThatAnswerCalls) {
  EXPECT_EQ(NiceOfAJobThread({}), 5);
  EXPECT_EQ(NiceOfAJobThread({"--worker_nice=0"}), 0);
  EXPECT_EQ(NiceOfAJobThread({"--worker_nice=12"}), 12);
}

}  // namespace
}  // namespace policy_reuse::testing
