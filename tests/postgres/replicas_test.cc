// Three prserver replicas on one PostgreSQL database (a fresh one of the
// test cluster), real processes on OS-picked loopback ports: jobs submitted
// to any replica run once on some replica; a replica killed mid-run loses
// its jobs to the others after its lease, and they finish with what an
// uninterrupted run learns; a watcher on one replica follows a job running
// on another, every event, across the kill; a cancel sent to a third
// replica stops a job running on another; and the database itself
// restarted and crashed under running replicas loses nothing.
#include <signal.h>

#include <atomic>
#include <chrono>
#include <fstream>
#include <functional>
#include <iostream>
#include <map>
#include <memory>
#include <set>
#include <string>
#include <thread>
#include <tuple>
#include <vector>

#include "absl/status/status.h"
#include "absl/strings/match.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "absl/synchronization/mutex.h"
#include "absl/time/clock.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/postgres/pg_test_cluster.h"
#include "tests/postgres/private_cluster.h"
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
    StartReplicas();
  }
  // Starts kReplicas prservers (one worker each, short leases, logging to
  // files) on pg_, with `extra_flags` after the common ones. A fatal
  // failure when one does not start.
  void StartReplicas(const std::vector<std::string>& extra_flags = {}) {
    for (int i = 0; i < kReplicas; ++i) {
      PrserverOptions options;
      options.db_path = dir_.path() + "/replica" + std::to_string(i);
      options.flags = {"--db=" + pg_->uri(), "--workers=1", kLeaseFlag, "--checkpoint_trials=500"};
      options.flags.insert(options.flags.end(), extra_flags.begin(), extra_flags.end());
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

// A watcher as a client writes one: it follows the job to its end, and
// when a stream breaks it watches again from the last event it got.
struct Followed {
  std::vector<pb::JobEvent> events;
  int reconnects = 0;
  std::string breaks;  // How each broken stream ended.
};

bool EndsTheJob(const pb::JobEvent& e) {
  return e.has_state_change() && (e.state_change().state() == pb::JOB_STATE_SUCCEEDED ||
                                  e.state_change().state() == pb::JOB_STATE_FAILED ||
                                  e.state_change().state() == pb::JOB_STATE_CANCELLED);
}

Followed Follow(pb::PolicyReuse::Stub& stub, const std::string& job) {
  Followed out;
  const absl::Time deadline = absl::Now() + absl::Seconds(60);
  while (absl::Now() < deadline) {
    const int64_t after = out.events.empty() ? 0 : out.events.back().sequence();
    WatchResult w = Watch(stub, job, after);
    out.events.insert(out.events.end(), w.events.begin(), w.events.end());
    if (!out.events.empty() && EndsTheJob(out.events.back())) return out;
    ++out.reconnects;
    absl::StrAppend(&out.breaks, out.breaks.empty() ? "" : "; ", w.status.error_code(), " ",
                    w.status.error_message());
    absl::SleepFor(absl::Milliseconds(100));
  }
  ADD_FAILURE() << job << ": no end within 60 s";
  return out;
}

// The rank of a state in the lifecycle's order, which a job only climbs
// (a reclaim is RUNNING -> RUNNING, in one transaction).
int Rank(pb::JobState state) {
  switch (state) {
    case pb::JOB_STATE_UNSPECIFIED:  // Not seen yet.
      return 0;
    case pb::JOB_STATE_QUEUED:
      return 1;
    case pb::JOB_STATE_RUNNING:
      return 2;
    default:
      return 3;
  }
}

// Three replicas on a cluster of their own, which the test restarts and
// crashes (the shared cluster serves other tests at the same time). Short
// leases, and a short retry window so that a call during the outage
// answers within a second.
class ReplicasRestartTest : public ReplicasTest {
 protected:
  void SetUp() override {
    PR_REQUIRE_POSTGRES(shared);
    cluster_ = std::make_unique<PrivateCluster>(dir_.path() + "/cluster");
    const absl::Status started = cluster_->Start();
    ASSERT_TRUE(started.ok()) << started;
    pg_ = PgDatabase::Create(cluster_->uri());
    StartReplicas({"--pg_retry_seconds=1", "--log_level=info",
                   // The cluster runs with synchronous_commit off, whose
                   // crash loses the last commits: on for prserver.
                   "--durability=full"});
  }
  void TearDown() override {
    if (HasFailure()) {
      for (int i = 0; i < static_cast<int>(replicas_.size()); ++i) {
        std::cerr << "--- replica " << i << " (pid " << replicas_[i]->pid() << "), its log's end:\n"
                  << replicas_[i]->LogTail(8000) << "\n";
      }
    }
    ReplicasTest::TearDown();
    cluster_.reset();  // After the replicas and their database.
  }
  // trials_done of `job`, or -1 when it cannot be read.
  int TrialsDone(const std::string& job) {
    grpc::ClientContext context;
    context.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(5));
    pb::GetJobRequest request;
    request.set_name(job);
    pb::Job now;
    if (!stubs_[0]->GetJob(&context, request, &now).ok()) return -1;
    return IsEnded(now) ? -2 : now.progress().trials_done();
  }

  std::unique_ptr<PrivateCluster> cluster_;
};

TEST_F(ReplicasRestartTest, ARestartAndACrashOfTheDatabaseLoseNothingAndChangeNoResult) {
  constexpr int kJobs = 3;
  // Enough that every job still runs when the database crashes, about 2 s
  // after they start, also on a loaded machine.
  constexpr int kTrials = 12000;
  // The uninterrupted runs, on a server of its own, at the same time.
  PrserverProcess single({.db_path = dir_.path() + "/single.db", .flags = {"--workers=3"}});
  ASSERT_TRUE(single.Start().ok());
  auto single_stub = single.NewStub();
  ImportOfficeLibrary(*single_stub);
  ImportOfficeLibrary(*stubs_[0]);
  std::vector<std::string> jobs;
  std::vector<std::string> twins;
  for (int i = 0; i < kJobs; ++i) {
    twins.push_back(
        Submit(*single_stub, SlowSpec(kTrials, 61 + i, absl::StrCat("twin", i))).name());
    jobs.push_back(Submit(*stubs_[i], SlowSpec(kTrials, 61 + i, absl::StrCat("job", i))).name());
  }
  // A watcher of each job on a replica it was not submitted to, from its
  // first event to its end, across both outages.
  std::vector<Followed> followed(kJobs);
  absl::Mutex backwards_mu;
  std::vector<std::string> backwards;  // What moved backwards.
  std::atomic<bool> done{false};
  std::vector<std::thread> watchers;
  std::thread observer;
  // Joined however the test leaves (an ASSERT returns early).
  const auto join = [&] {
    for (std::thread& t : watchers) {
      if (t.joinable()) t.join();
    }
    done = true;
    if (observer.joinable()) observer.join();
  };
  struct AtExit {
    std::function<void()> f;
    ~AtExit() { f(); }
  } joined_at_exit{join};
  for (int i = 0; i < kJobs; ++i) {
    watchers.emplace_back([&, i] { followed[i] = Follow(*stubs_[(i + 1) % kReplicas], jobs[i]); });
  }
  // Every change a client can see only moves forwards: state, progress,
  // last event.
  observer = std::thread([&] {
    std::vector<pb::Job> seen(kJobs);
    while (!done.load()) {
      for (int i = 0; i < kJobs; ++i) {
        grpc::ClientContext context;
        context.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(5));
        pb::GetJobRequest request;
        request.set_name(jobs[i]);
        pb::Job now;
        if (!stubs_[i % kReplicas]->GetJob(&context, request, &now).ok()) continue;
        const pb::Job& before = seen[i];
        if (Rank(now.state()) < Rank(before.state()) ||
            now.progress().trials_done() < before.progress().trials_done() ||
            now.last_sequence() < before.last_sequence()) {
          absl::MutexLock lock(&backwards_mu);
          backwards.push_back(absl::StrCat(jobs[i], ": ", before.ShortDebugString(), " -> ",
                                           now.ShortDebugString()));
        }
        seen[i] = now;
      }
      absl::SleepFor(absl::Milliseconds(20));
    }
  });
  const absl::Time start = absl::Now();
  const auto mark = [&](const char* what) {
    std::cerr << absl::FormatDuration(absl::Now() - start) << ": " << what << "\n";
  };
  for (const std::string& job : jobs) ASSERT_GE(AwaitRunning(job, 300), 0);
  mark("all running");

  // 1. A restart: every session ends, the server is back within a second.
  std::vector<int> at_restart;
  at_restart.reserve(jobs.size());
  for (const std::string& job : jobs) at_restart.push_back(TrialsDone(job));
  ASSERT_EQ(cluster_->Run("restart"), 0);
  // Each job goes on past where it was.
  for (int i = 0; i < kJobs; ++i) {
    const absl::Time deadline = absl::Now() + absl::Seconds(20);
    int now = TrialsDone(jobs[i]);
    while (now >= 0 && now <= at_restart[i] + 200 && absl::Now() < deadline) {
      absl::SleepFor(absl::Milliseconds(20));
      now = TrialsDone(jobs[i]);
    }
    ASSERT_GT(now, at_restart[i]) << jobs[i] << " did not go on after the restart (-2: ended)";
  }

  // 2. A crash (immediate stop: no shutdown checkpoint, crash recovery at
  // the start), down for longer than a lease and than the retry window.
  mark("all went on after the restart");
  ASSERT_EQ(cluster_->Run("down"), 0);
  const absl::Time down = absl::Now();
  mark("down");
  std::vector<grpc::Status> refusals(kReplicas);
  std::vector<std::thread> submitters;
  submitters.reserve(kReplicas);
  for (int i = 0; i < kReplicas; ++i) {
    submitters.emplace_back([&, i] {
      grpc::ClientContext context;
      context.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(10));
      pb::SubmitTaskRequest request;
      *request.mutable_spec() = OfficeSpec(3, 3, 90 + i);
      pb::Job refused;
      refusals[i] = stubs_[i]->SubmitTask(&context, request, &refused);
    });
  }
  for (std::thread& t : submitters) t.join();
  for (int i = 0; i < kReplicas; ++i) {
    const grpc::Status& s = refusals[i];
    EXPECT_EQ(s.error_code(), grpc::StatusCode::UNAVAILABLE) << i << ": " << s.error_message();
    // Says what is unreachable (the URI, without any password).
    EXPECT_THAT(s.error_message(), ::testing::HasSubstr("PostgreSQL at " + pg_->uri())) << i;
  }
  mark("submits refused");
  absl::SleepFor(absl::Seconds(2.5) - (absl::Now() - down));
  ASSERT_EQ(cluster_->Run("up"), 0);
  mark("up");
  // Submits work again.
  pb::JobSpec after_spec = OfficeSpec(3, 3, 93);
  after_spec.mutable_total_trials()->set_value(300);
  after_spec.set_skip_library(true);
  const pb::Job after = Submit(*stubs_[1], after_spec);
  EXPECT_FALSE(after.name().empty());

  join();
  mark("every watcher saw its job end");
  {
    absl::MutexLock lock(&backwards_mu);
    EXPECT_THAT(backwards, ::testing::IsEmpty());
  }
  EXPECT_EQ(WaitForState(*stubs_[2], after.name(), pb::JOB_STATE_SUCCEEDED).name(), after.name());
  // Only the acknowledged jobs exist: a refused submit made none.
  EXPECT_EQ(pg_->Query("SELECT COUNT(*) FROM jobs"), std::to_string(kJobs + 1));
  for (int i = 0; i < kJobs; ++i) {
    SCOPED_TRACE(jobs[i]);
    const std::vector<pb::JobEvent>& events = followed[i].events;
    ExpectGapless(events);
    int ends = 0;
    int completed = 0;
    for (const pb::JobEvent& e : events) {
      ends += EndsTheJob(e);
      completed += e.has_completed();
    }
    EXPECT_EQ(ends, 1);
    EXPECT_EQ(completed, 1);
    ASSERT_FALSE(events.empty());
    EXPECT_EQ(events.back().state_change().state(), pb::JOB_STATE_SUCCEEDED);
    const pb::Job done_job = WaitForState(*stubs_[i], jobs[i], pb::JOB_STATE_SUCCEEDED);
    const pb::Job twin = WaitForState(*single_stub, twins[i], pb::JOB_STATE_SUCCEEDED);
    // Bit for bit what the uninterrupted run learned.
    const WatchResult twin_events = Watch(*single_stub, twins[i]);
    ASSERT_TRUE(twin_events.status.ok());
    const auto trials = Trials(events);
    const auto twin_trials = Trials(twin_events.events);
    EXPECT_EQ(static_cast<int>(trials.size()), kTrials);
    EXPECT_EQ(trials.size(), twin_trials.size());
    for (size_t t = 0; t < std::min(trials.size(), twin_trials.size()); ++t) {
      // The first difference only: the whole lists are long.
      ASSERT_EQ(trials[t], twin_trials[t]) << "trial event " << t;
    }
    const std::vector<double> learned =
        PolicyValues(*stubs_[i], "policies/" + done_job.spec().policy_id());
    ASSERT_FALSE(learned.empty());
    EXPECT_EQ(learned, PolicyValues(*single_stub, "policies/" + twin.spec().policy_id()));
    EXPECT_EQ(done_job.result().test_gain(), twin.result().test_gain());
    EXPECT_EQ(done_job.result().average_gain(), twin.result().average_gain());
    std::cerr << jobs[i] << ": restarts " << done_job.restarts() << ", watcher reconnects "
              << followed[i].reconnects << " (" << followed[i].breaks << ")\n";
  }
  mark("checked");
  for (int i = 0; i < kReplicas; ++i) {
    EXPECT_FALSE(replicas_[i]->EndedByItself().has_value()) << replicas_[i]->LogTail();
    // An idle worker that cannot claim says so once for the whole outage
    // (not at every try), and once that it can again.
    std::ifstream log_file(replicas_[i]->log_path());
    int failing = 0;
    int again = 0;
    for (std::string line; std::getline(log_file, line);) {
      failing += absl::StrContains(line, "cannot claim");
      again += absl::StrContains(line, "can claim jobs again");
    }
    std::cerr << "replica " << i << ": " << failing << " line(s) of failing claims\n";
    EXPECT_LE(failing, 1) << replicas_[i]->LogTail(8000);
    EXPECT_EQ(again, failing) << replicas_[i]->LogTail(8000);
  }
}

}  // namespace
}  // namespace policy_reuse::testing
