// The job lifecycle under failure, seen from outside: a second server on the
// same database, resumed jobs cancelled before they catch up, late cancels,
// checkpoints across repeated crashes, corrupt rows.
#include <sqlite3.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/service/test_util.h"

namespace policy_reuse::testing {
namespace {

using ::testing::HasSubstr;

// Runs one SQL statement on the database file, as an outside tool would.
void ExecSql(const std::string& db_path, const std::string& sql) {
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open(db_path.c_str(), &db), SQLITE_OK);
  char* error = nullptr;
  const int rc = sqlite3_exec(db, sql.c_str(), nullptr, nullptr, &error);
  EXPECT_EQ(rc, SQLITE_OK) << (error ? error : "");
  sqlite3_free(error);
  sqlite3_close(db);
}

bool IsTerminalState(const pb::JobEvent& e) {
  const pb::JobState s = e.state_change().state();
  return s == pb::JOB_STATE_SUCCEEDED || s == pb::JOB_STATE_FAILED || s == pb::JOB_STATE_CANCELLED;
}

// Gapless, with exactly one terminal event, the last.
void ExpectCompleteStream(const std::vector<pb::JobEvent>& events, pb::JobState terminal) {
  ExpectGapless(events);
  ASSERT_FALSE(events.empty());
  EXPECT_EQ(events.back().state_change().state(), terminal) << events.back().DebugString();
  int terminal_events = 0;
  for (const auto& e : events) terminal_events += e.has_state_change() && IsTerminalState(e);
  EXPECT_EQ(terminal_events, 1);
}

class LifecycleTest : public ServiceTest {
 protected:
  LifecycleTest() : ServiceTest({"--workers=1"}) {}
  std::string db() const { return dir_.path() + "/library.db"; }
};

TEST_F(LifecycleTest, SecondServerOnTheSameDatabaseRefusesToStart) {
  const PrserverExit second =
      RunPrserverToExit({"--listen=127.0.0.1:0", "--db=" + db()}, dir_.path() + "/second.err");
  ASSERT_NE(second.status, -1) << "the second server kept running";
  EXPECT_EQ(second.exit_code(), 1) << DescribeWaitStatus(second.status);
  EXPECT_THAT(second.stderr_text, HasSubstr("is in use by another prserver"));
  EXPECT_THAT(second.stderr_text, HasSubstr(std::to_string(server_.pid())));
  // The first one is untouched and still serves.
  const pb::Job job = Submit(*stub_, OfficeSpec(3, 3));
  WaitForState(*stub_, job.name(), pb::JOB_STATE_SUCCEEDED);
}

TEST_F(LifecycleTest, ResumedJobCancelledBeforeCatchingUpEndsWithItsTerminalEvent) {
  // No checkpoint, so the resumed run starts over and regenerates what is
  // stored; it is cancelled long before it catches up.
  ServerProcess server(dir_.path() + "/resume.db", {"--workers=1", "--checkpoint_trials=100000000",
                                                    "--checkpoint_interval=1h"});
  server.Start();
  auto stub = server.NewStub();
  const pb::Job job = Submit(*stub, SlowOfficeSpec(5, 5, 21));
  const pb::Job before = WaitForTrials(*stub, job.name(), 3000);
  std::this_thread::sleep_for(std::chrono::milliseconds(300));  // Let a batch commit.
  server.Kill();
  server.Start();
  stub = server.NewStub();
  const pb::Job resumed = GetJob(*stub, job.name());
  EXPECT_GE(resumed.progress().trials_done(), before.progress().trials_done());
  pb::Job cancelled;
  ASSERT_TRUE(Cancel(*stub, job.name(), &cancelled).ok());
  const pb::Job ended = WaitForState(*stub, job.name(), pb::JOB_STATE_CANCELLED);
  EXPECT_GE(ended.progress().trials_done(), resumed.progress().trials_done());
  const WatchResult all = Watch(*stub, job.name());
  ASSERT_TRUE(all.status.ok()) << all.status.error_message();
  ExpectCompleteStream(all.events, pb::JOB_STATE_CANCELLED);
  EXPECT_EQ(ended.last_sequence(), all.events.back().sequence());
}

TEST_F(LifecycleTest, AcceptedCancelNeverEndsSucceededEvenDuringTheFinalTest) {
  // One learning trial, then a greedy test of 1000 trials x H = 10000 steps
  // that lasts long enough for the cancel to arrive during it.
  pb::JobSpec spec = OfficeSpec(5, 5, 22);
  spec.set_from_scratch(true);
  spec.mutable_total_trials()->set_value(1);
  spec.mutable_horizon()->set_value(10000);
  spec.set_policy_id("late");
  const pb::Job job = Submit(*stub_, spec);
  WaitForTrials(*stub_, job.name(), 1);
  pb::Job response;
  const grpc::Status s = Cancel(*stub_, job.name(), &response);
  const pb::Job ended = GetJob(*stub_, job.name());
  if (s.ok()) {
    EXPECT_EQ(WaitForState(*stub_, job.name(), pb::JOB_STATE_CANCELLED).state(),
              pb::JOB_STATE_CANCELLED);
    grpc::ClientContext context;
    pb::GetPolicyRequest get;
    get.set_name("policies/late");
    pb::Policy policy;
    EXPECT_EQ(stub_->GetPolicy(&context, get, &policy).error_code(), grpc::StatusCode::NOT_FOUND);
  } else {
    // Too late: the job had ended, and the cancel says so.
    EXPECT_EQ(s.error_code(), grpc::StatusCode::FAILED_PRECONDITION) << s.error_message();
    EXPECT_EQ(ended.state(), pb::JOB_STATE_SUCCEEDED);
  }
  const WatchResult all = Watch(*stub_, job.name());
  ExpectCompleteStream(all.events, ended.state());
}

TEST_F(LifecycleTest, LongJobFinishesAcrossRepeatedCrashesFromItsCheckpoints) {
  ServerProcess server(dir_.path() + "/crash.db", {"--workers=1", "--checkpoint_trials=2000"});
  server.Start();
  auto stub = server.NewStub();
  ImportOfficeLibrary(*stub);
  pb::JobSpec spec = OfficeSpec(12, 15, 23);
  spec.mutable_total_trials()->set_value(100000);
  for (int i = 1; i <= 4; ++i) spec.add_candidate_policies("policies/omega" + std::to_string(i));
  spec.set_policy_id("crashed");
  // Slow by construction, so that every crash finds it running: with
  // gamma 0 it learns nothing, and its trials wander for up to H = 1000
  // steps once the reused policy's influence has decayed.
  spec.mutable_gamma()->set_value(0);
  spec.mutable_horizon()->set_value(1000);
  const pb::Job job = Submit(*stub, spec);
  int last_progress = 0;
  for (int cycle = 0; cycle < 4; ++cycle) {
    const pb::Job seen = WaitForTrials(*stub, job.name(), last_progress + 6000);
    ASSERT_EQ(seen.state(), pb::JOB_STATE_RUNNING) << "the job ended before crash " << cycle;
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    server.Kill();
    server.Start();
    stub = server.NewStub();
    const pb::Job resumed = GetJob(*stub, job.name());
    EXPECT_GE(resumed.progress().trials_done(), seen.progress().trials_done()) << cycle;
    last_progress = resumed.progress().trials_done();
  }
  const pb::Job done = WaitForState(*stub, job.name(), pb::JOB_STATE_SUCCEEDED);
  EXPECT_EQ(done.restarts(), 4);
  const WatchResult all = Watch(*stub, job.name());
  ExpectCompleteStream(all.events, pb::JOB_STATE_SUCCEEDED);
  EXPECT_EQ(CountTrialEvents(all.events), 100000);

  // Exactly what an uninterrupted run learns.
  spec.set_policy_id("uninterrupted");
  const pb::Job again = Submit(*stub, spec);
  const pb::Job clean = WaitForState(*stub, again.name(), pb::JOB_STATE_SUCCEEDED);
  EXPECT_EQ(clean.result().average_gain(), done.result().average_gain());
  EXPECT_EQ(clean.result().test_gain(), done.result().test_gain());
  EXPECT_EQ(PolicyValues(*stub, "policies/crashed"), PolicyValues(*stub, "policies/uninterrupted"));
  // And every trial event is the same, trial for trial.
  const WatchResult reference = Watch(*stub, again.name());
  std::vector<double> crashed_gains, clean_gains;
  for (const auto& e : all.events)
    if (e.has_trial()) crashed_gains.push_back(e.trial().average_gain());
  for (const auto& e : reference.events)
    if (e.has_trial()) clean_gains.push_back(e.trial().average_gain());
  EXPECT_EQ(crashed_gains, clean_gains);
}

TEST_F(LifecycleTest, CorruptRowsDoNotStopTheServerOrAList) {
  pb::JobSpec spec = OfficeSpec(5, 5, 24);
  spec.mutable_total_trials()->set_value(1000000);
  spec.set_from_scratch(true);
  const pb::Job running = Submit(*stub_, spec);
  WaitForTrials(*stub_, running.name(), 10);
  const pb::Job queued = Submit(*stub_, spec);
  const pb::Job fine = Submit(*stub_, spec);
  server_.Kill();
  const std::string running_id = running.name().substr(5), queued_id = queued.name().substr(5);
  ExecSql(db(),
          "UPDATE jobs SET data = x'ffff01' WHERE id IN (" + running_id + ", " + queued_id + ")");
  // A row from before Job.error was a Status: field 6 held the text,
  // "DATA_LOSS: old" (tag 0x32, 14 bytes).
  ExecSql(db(), "UPDATE jobs SET data = data || x'320e444154415f4c4f53533a206f6c64' WHERE id = " +
                    fine.name().substr(5));
  server_.Start();
  stub_ = server_.NewStub();
  const pb::Job legacy = GetJob(*stub_, fine.name());
  EXPECT_EQ(legacy.error().code(), grpc::StatusCode::DATA_LOSS);
  EXPECT_EQ(legacy.error().message(), "old");
  for (const pb::Job& bad : {running, queued}) {
    const pb::Job job = GetJob(*stub_, bad.name());
    EXPECT_EQ(job.state(), pb::JOB_STATE_FAILED) << bad.name();
    EXPECT_EQ(job.error().code(), grpc::StatusCode::DATA_LOSS) << bad.name();
    EXPECT_THAT(job.error().message(), HasSubstr("does not parse")) << bad.name();
    const WatchResult events = Watch(*stub_, bad.name());
    ASSERT_TRUE(events.status.ok());
    EXPECT_EQ(events.events.back().state_change().state(), pb::JOB_STATE_FAILED);
  }
  grpc::ClientContext context;
  pb::ListJobsRequest request;
  pb::ListJobsResponse page;
  ASSERT_TRUE(stub_->ListJobs(&context, request, &page).ok());
  EXPECT_EQ(page.jobs_size(), 3);
  // The healthy job still runs.
  WaitForTrials(*stub_, fine.name(), 10);
  pb::Job cancelled;
  EXPECT_TRUE(Cancel(*stub_, fine.name(), &cancelled).ok());
}

TEST_F(LifecycleTest, RecoveryIsDoneBeforeTheFirstCallIsServed) {
  pb::JobSpec spec = OfficeSpec(5, 5, 25);
  spec.mutable_total_trials()->set_value(1000000);
  spec.set_from_scratch(true);
  const pb::Job job = Submit(*stub_, spec);
  WaitForTrials(*stub_, job.name(), 10);
  server_.Kill();
  server_.Start();
  stub_ = server_.NewStub();
  // The very first answer already shows the job re-queued (restart counted).
  const pb::Job seen = GetJob(*stub_, job.name());
  EXPECT_EQ(seen.restarts(), 1);
  pb::Job cancelled;
  EXPECT_TRUE(Cancel(*stub_, job.name(), &cancelled).ok());
}

}  // namespace
}  // namespace policy_reuse::testing
