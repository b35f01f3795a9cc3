// The three tiers of thread priority (server/thread_priority.h), seen from
// outside: the thread running a job has the --worker_nice value.
#include <algorithm>
#include <chrono>
#include <string>
#include <thread>

#include "gtest/gtest.h"
#include "tests/service/test_util.h"
#include "tests/support/thread_stats.h"

namespace policy_reuse::testing {
namespace {

// The server's busiest thread but the main one (which opened the store):
// the one running the job.
ThreadStat BusiestWorker(pid_t pid) {
  ThreadStat busiest;
  for (const auto& [tid, t] : ReadThreadStats(pid)) {
    if (tid != pid && t.on_cpu > busiest.on_cpu) busiest = t;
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
  for (int i = 0; i < 200 && worker.on_cpu < 0.05; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    worker = BusiestWorker(server.pid());
  }
  EXPECT_GE(worker.on_cpu, 0.05) << "the job's thread hardly ran";
  // The nice value the server started with: its main thread's.
  return {ReadThreadStat(server.pid(), server.pid()).value_or(ThreadStat{}).nice, worker.nice};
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
