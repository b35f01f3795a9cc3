// Three prserver replicas on one PostgreSQL database (a fresh one of the
// test cluster), real processes on OS-picked loopback ports: jobs submitted
// to any replica run once on some replica; a replica killed mid-run loses
// its jobs to the others after its lease, and they finish with what an
// uninterrupted run learns; a watcher on one replica follows a job running
// on another, every event, across the kill; a cancel sent to a third
// replica stops a job running on another.
#include <signal.h>

#include <atomic>
#include <map>
#include <memory>
#include <set>
#include <string>
#include <thread>
#include <tuple>
#include <vector>

#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "absl/time/clock.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/postgres/pg_test_cluster.h"
#include "tests/service/test_util.h"
#include "tests/support/prserver_process.h"
#include "tests/support/temp_dir.h"

namespace policy_reuse::testing {
namespace {

constexpr int kReplicas = 3;
// Short, so that a killed replica's jobs move on quickly.
constexpr char kLeaseFlag[] = "--lease_seconds=1";

// Slow by construction, so a test acts while the job runs.
pb::JobSpec SlowSpec(int trials, uint64_t seed, const std::string& policy_id) {
  pb::JobSpec spec = SlowReuseSpec(trials, seed);
  spec.set_policy_id(policy_id);
  return spec;
}

// (trial, gain, steps) of every trial event: what two runs of one spec
// share, unlike the events' times.
std::vector<std::tuple<int, double, int>> Trials(const std::vector<pb::JobEvent>& events) {
  std::vector<std::tuple<int, double, int>> out;
  for (const auto& e : events) {
    if (e.has_trial()) out.emplace_back(e.trial().trial(), e.trial().gain(), e.trial().steps());
  }
  return out;
}

class ReplicasTest : public ::testing::Test {
 protected:
  void SetUp() override {
    PR_REQUIRE_POSTGRES(cluster);
    pg_ = PgDatabase::Create(cluster);
    for (int i = 0; i < kReplicas; ++i) {
      PrserverOptions options;
      options.db_path = dir_.path() + "/replica" + std::to_string(i);
      options.flags = {"--db=" + pg_->uri(), "--workers=1", kLeaseFlag, "--checkpoint_trials=500"};
      options.log_to_file = true;
      replicas_.push_back(std::make_unique<PrserverProcess>(options));
      const absl::Status started = replicas_.back()->Start();
      ASSERT_TRUE(started.ok()) << started;
      stubs_.push_back(replicas_.back()->NewStub());
    }
  }
  void TearDown() override {
    stubs_.clear();
    replicas_.clear();
    pg_.reset();
  }

  // The replica whose process holds the lease of `job` (RUNNING), or -1.
  int Runner(const std::string& job) {
    const std::string owner =
        pg_->Query("SELECT COALESCE(owner, '') FROM jobs WHERE state = 2 AND id = " +
                   job.substr(std::string("jobs/").size()));
    const std::vector<std::string> parts = absl::StrSplit(owner, ':');
    int pid = 0;
    if (parts.size() != 3 || !absl::SimpleAtoi(parts[1], &pid)) return -1;
    for (int i = 0; i < kReplicas; ++i) {
      if (replicas_[i]->running() && replicas_[i]->pid() == pid) return i;
    }
    return -1;
  }

  // Polls until `job` runs on some replica with at least `trials` done.
  int AwaitRunning(const std::string& job, int trials) {
    const absl::Time deadline = absl::Now() + absl::Seconds(20);
    while (absl::Now() < deadline) {
      const pb::Job now = GetJob(*stubs_[0], job);
      if (now.state() == pb::JOB_STATE_RUNNING && now.progress().trials_done() >= trials) {
        if (const int runner = Runner(job); runner >= 0) return runner;
      }
      if (IsEnded(now)) break;
      absl::SleepFor(absl::Milliseconds(20));
    }
    ADD_FAILURE() << job << " never ran " << trials << " trials on a replica";
    return -1;
  }

  static bool IsEnded(const pb::Job& job) {
    return job.state() == pb::JOB_STATE_SUCCEEDED || job.state() == pb::JOB_STATE_FAILED ||
           job.state() == pb::JOB_STATE_CANCELLED;
  }

  TempDir dir_;
  std::unique_ptr<PgDatabase> pg_;
  std::vector<std::unique_ptr<PrserverProcess>> replicas_;
  std::vector<std::unique_ptr<pb::PolicyReuse::Stub>> stubs_;
};

TEST_F(ReplicasTest, JobsSubmittedToEveryReplicaEachRunOnceWithAGaplessStream) {
  constexpr int kJobs = 30;
  constexpr int kTrials = 200;
  std::vector<std::string> names;
  for (int i = 0; i < kJobs; ++i) {
    pb::JobSpec spec = OfficeSpec(1 + i % 5, 1 + i % 3, 100 + i);
    spec.mutable_total_trials()->set_value(kTrials);
    spec.set_skip_library(true);
    names.push_back(Submit(*stubs_[i % kReplicas], spec).name());
  }
  EXPECT_EQ(std::set<std::string>(names.begin(), names.end()).size(), size_t{kJobs});
  for (int i = 0; i < kJobs; ++i) {
    // Watched on a replica other than the one it was submitted to.
    const WatchResult watched = Watch(*stubs_[(i + 1) % kReplicas], names[i]);
    ASSERT_TRUE(watched.status.ok()) << names[i] << ": " << watched.status.error_message();
    ExpectGapless(watched.events);
    EXPECT_EQ(CountTrialEvents(watched.events), kTrials) << names[i];
    int runs = 0;
    int ends = 0;
    for (const pb::JobEvent& e : watched.events) {
      if (!e.has_state_change()) continue;
      runs += e.state_change().state() == pb::JOB_STATE_RUNNING;
      ends += e.state_change().state() == pb::JOB_STATE_SUCCEEDED;
    }
    EXPECT_EQ(runs, 1) << names[i] << " was claimed more than once";
    EXPECT_EQ(ends, 1) << names[i];
    EXPECT_EQ(watched.events.back().state_change().state(), pb::JOB_STATE_SUCCEEDED);
    EXPECT_EQ(GetJob(*stubs_[(i + 2) % kReplicas], names[i]).restarts(), 0) << names[i];
  }
  // The replicas shared the work.
  EXPECT_GE(std::stoi(pg_->Query("SELECT COUNT(DISTINCT owner) FROM jobs")), 2);
}

TEST_F(ReplicasTest, AKilledReplicasJobIsResumedElsewhereAndLearnsWhatAnUninterruptedRunLearns) {
  constexpr int kTrials = 5000;
  // The uninterrupted run, on a server of its own, at the same time.
  PrserverProcess single({.db_path = dir_.path() + "/single.db", .flags = {"--workers=1"}});
  ASSERT_TRUE(single.Start().ok());
  auto single_stub = single.NewStub();
  ImportOfficeLibrary(*single_stub);
  const pb::Job twin = Submit(*single_stub, SlowSpec(kTrials, 31, "twin"));

  ImportOfficeLibrary(*stubs_[0]);
  const pb::Job job = Submit(*stubs_[0], SlowSpec(kTrials, 31, "resumed"));
  const int runner = AwaitRunning(job.name(), 600);
  ASSERT_GE(runner, 0);
  const int watcher = (runner + 1) % kReplicas;
  // A watcher on another replica follows it from the start, across the
  // kill, to its end.
  WatchResult watched;
  std::thread watch([&] { watched = Watch(*stubs_[watcher], job.name()); });
  replicas_[runner]->Kill();
  watch.join();
  ASSERT_TRUE(watched.status.ok()) << watched.status.error_message();
  ExpectGapless(watched.events);
  EXPECT_EQ(watched.events.back().state_change().state(), pb::JOB_STATE_SUCCEEDED);

  const pb::Job done = WaitForState(*stubs_[watcher], job.name(), pb::JOB_STATE_SUCCEEDED);
  EXPECT_EQ(done.restarts(), 1) << "the job was to be reclaimed once, after the kill";
  const pb::Job twin_done = WaitForState(*single_stub, twin.name(), pb::JOB_STATE_SUCCEEDED);
  EXPECT_EQ(twin_done.restarts(), 0);
  // Bit for bit: the same trials, the same learned policy, the same result.
  const WatchResult twin_events = Watch(*single_stub, twin.name());
  ASSERT_TRUE(twin_events.status.ok());
  EXPECT_EQ(Trials(watched.events), Trials(twin_events.events));
  EXPECT_EQ(static_cast<int>(Trials(watched.events).size()), kTrials);
  const std::vector<double> learned = PolicyValues(*stubs_[watcher], "policies/resumed");
  ASSERT_FALSE(learned.empty());
  EXPECT_EQ(learned, PolicyValues(*single_stub, "policies/twin"));
  EXPECT_EQ(done.result().test_gain(), twin_done.result().test_gain());
  EXPECT_EQ(done.result().average_gain(), twin_done.result().average_gain());
}

TEST_F(ReplicasTest, AReplicaPausedPastItsLeaseLosesTheJobAndWritesNothingWhenItWakes) {
  ImportOfficeLibrary(*stubs_[0]);
  constexpr int kTrials = 4000;
  const pb::Job job = Submit(*stubs_[0], SlowSpec(kTrials, 51, "paused"));
  const int runner = AwaitRunning(job.name(), 300);
  ASSERT_GE(runner, 0);
  const int other = (runner + 1) % kReplicas;
  // Frozen (SIGSTOP) for longer than its lease: another replica takes the
  // job over, and the frozen one, woken, finds its lease gone.
  ASSERT_EQ(kill(replicas_[runner]->pid(), SIGSTOP), 0);
  const absl::Time deadline = absl::Now() + absl::Seconds(20);
  while (Runner(job.name()) == runner && absl::Now() < deadline) {
    absl::SleepFor(absl::Milliseconds(20));
  }
  const int taker = Runner(job.name());
  ASSERT_EQ(kill(replicas_[runner]->pid(), SIGCONT), 0);
  ASSERT_NE(taker, runner) << "no replica reclaimed the job of the frozen one";
  const pb::Job done = WaitForState(*stubs_[other], job.name(), pb::JOB_STATE_SUCCEEDED);
  EXPECT_EQ(done.restarts(), 1);
  const WatchResult all = Watch(*stubs_[runner], job.name());
  ASSERT_TRUE(all.status.ok()) << all.status.error_message();
  ExpectGapless(all.events);
  std::set<int> trials;
  for (const auto& e : all.events) {
    if (e.has_trial()) {
      EXPECT_TRUE(trials.insert(e.trial().trial()).second) << e.trial().trial();
    }
  }
  EXPECT_EQ(static_cast<int>(trials.size()), kTrials);
  // The woken replica said that its run stopped, and stays up.
  const std::string log = replicas_[runner]->LogTail(20000);
  EXPECT_THAT(log, ::testing::AnyOf(::testing::HasSubstr(job.name() + ": lost its lease"),
                                    ::testing::HasSubstr(job.name() + ": stale run stops")))
      << log;
  EXPECT_FALSE(replicas_[runner]->EndedByItself().has_value());
}

TEST_F(ReplicasTest, ACancelSentToAThirdReplicaStopsAJobRunningOnAnother) {
  ImportOfficeLibrary(*stubs_[0]);
  const pb::Job job = Submit(*stubs_[0], SlowSpec(1000000, 41, "never"));
  const int runner = AwaitRunning(job.name(), 50);
  ASSERT_GE(runner, 0);
  // Neither the runner nor (when it can be) the replica it was submitted to.
  int third = (runner + 1) % kReplicas;
  if (third == 0) third = (runner + 2) % kReplicas;
  const absl::Time sent = absl::Now();
  grpc::ClientContext context;
  pb::CancelJobRequest cancel;
  cancel.set_name(job.name());
  pb::Job answer;
  ASSERT_TRUE(stubs_[third]->CancelJob(&context, cancel, &answer).ok());
  const pb::Job ended = WaitForState(*stubs_[third], job.name(), pb::JOB_STATE_CANCELLED);
  // Bounded: the runner hears of it through the change feed, far within
  // one lease, and CancelJob waits for the end.
  EXPECT_EQ(answer.state(), pb::JOB_STATE_CANCELLED);
  EXPECT_LT(absl::Now() - sent, absl::Seconds(5));
  const WatchResult all = Watch(*stubs_[third], job.name());
  ASSERT_TRUE(all.status.ok());
  ExpectGapless(all.events);
  EXPECT_EQ(all.events.back().state_change().state(), pb::JOB_STATE_CANCELLED);
  EXPECT_EQ(all.events.back().sequence(), ended.last_sequence());
  grpc::ClientContext get_context;
  pb::GetPolicyRequest get;
  get.set_name("policies/never");
  pb::Policy policy;
  EXPECT_EQ(stubs_[runner]->GetPolicy(&get_context, get, &policy).error_code(),
            grpc::StatusCode::NOT_FOUND);
}

}  // namespace
}  // namespace policy_reuse::testing
