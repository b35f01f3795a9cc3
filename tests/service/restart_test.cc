// Restarts: jobs queued or running when the server stops (gracefully or by a
// crash) finish after the next start, with their events intact.
#include <set>

#include "gtest/gtest.h"
#include "tests/service/test_util.h"

namespace policy_reuse::testing {
namespace {

class RestartTest : public ServiceTest {
 protected:
  RestartTest() : ServiceTest({"--workers=1"}) {}

  void ExpectEachTrialOnce(const std::vector<pb::JobEvent>& events, int trials) {
    std::set<int> seen;
    for (const auto& e : events) {
      if (e.has_trial()) {
        EXPECT_TRUE(seen.insert(e.trial().trial()).second) << e.trial().trial();
      }
    }
    EXPECT_EQ(static_cast<int>(seen.size()), trials);
    if (!seen.empty()) {
      EXPECT_EQ(*seen.rbegin(), trials);
    }
  }
};

TEST_F(RestartTest, RunningAndQueuedJobsFinishAfterGracefulRestart) {
  ImportOfficeLibrary(*stub_);
  // Seconds of work, while the restart below comes after 400 events
  // (milliseconds); the rerun below reuses the same four candidates.
  pb::JobSpec long_spec = SlowReuseSpec(15000, 11);
  long_spec.set_policy_id("long");
  const pb::Job running = Submit(*stub_, long_spec);
  pb::JobSpec short_spec = OfficeSpec(10, 17, 12);
  short_spec.set_policy_id("short");
  const pb::Job queued = Submit(*stub_, short_spec);

  const WatchResult before = Watch(*stub_, running.name(), 0, 400);
  ASSERT_EQ(before.events.size(), 400u);
  Restart();

  const pb::Job resumed = WaitForState(*stub_, running.name(), pb::JOB_STATE_SUCCEEDED);
  ASSERT_EQ(resumed.restarts(), 1) << "the job ended before the restart; the test tested nothing";
  const pb::Job second = WaitForState(*stub_, queued.name(), pb::JOB_STATE_SUCCEEDED);
  EXPECT_EQ(second.restarts(), 0);

  const WatchResult all = Watch(*stub_, running.name());
  ASSERT_TRUE(all.status.ok());
  ExpectGapless(all.events);
  ExpectEachTrialOnce(all.events, 15000);
  // What a client saw before the restart is exactly the stored prefix.
  for (size_t i = 0; i < before.events.size(); ++i) {
    ASSERT_EQ(all.events[i].SerializeAsString(), before.events[i].SerializeAsString()) << i;
  }
  const WatchResult short_events = Watch(*stub_, queued.name());
  ExpectGapless(short_events.events);
  ExpectEachTrialOnce(short_events.events, 2000);

  // The resumed job learned exactly what an uninterrupted run learns.
  long_spec.set_policy_id("long-again");
  const pb::Job again = Submit(*stub_, long_spec);
  WaitForState(*stub_, again.name(), pb::JOB_STATE_SUCCEEDED);
  EXPECT_EQ(PolicyValues(*stub_, "policies/long"), PolicyValues(*stub_, "policies/long-again"));
}

TEST_F(RestartTest, RunningJobSurvivesACrash) {
  pb::JobSpec spec = OfficeSpec(12, 15, 13);
  spec.mutable_total_trials()->set_value(30000);
  // Slow by construction (it never learns, so every trial walks up to H =
  // 1000 steps: seconds in all), so the crash always finds it running.
  spec.mutable_gamma()->set_value(0);
  spec.mutable_horizon()->set_value(1000);
  const pb::Job job = Submit(*stub_, spec);
  const WatchResult before = Watch(*stub_, job.name(), 0, 1000);
  ASSERT_EQ(before.events.size(), 1000u);
  server_.Kill();
  server_.Start();
  stub_ = server_.NewStub();
  // A watcher resuming from what it saw gets the rest, gapless.
  const WatchResult rest = Watch(*stub_, job.name(), before.events.back().sequence());
  ASSERT_TRUE(rest.status.ok()) << rest.status.error_message();
  ExpectGapless(rest.events, before.events.back().sequence());
  std::vector<pb::JobEvent> all = before.events;
  all.insert(all.end(), rest.events.begin(), rest.events.end());
  ExpectEachTrialOnce(all, 30000);
  EXPECT_EQ(all.back().state_change().state(), pb::JOB_STATE_SUCCEEDED);
  const pb::Job done = WaitForState(*stub_, job.name(), pb::JOB_STATE_SUCCEEDED);
  EXPECT_EQ(done.restarts(), 1);
}

TEST_F(RestartTest, OpenWatchEndsWithUnavailableOnShutdown) {
  pb::JobSpec spec = OfficeSpec(12, 15, 14);
  spec.mutable_total_trials()->set_value(1000000);
  const pb::Job job = Submit(*stub_, spec);
  pb::WatchJobRequest request;
  request.set_name(job.name());
  grpc::ClientContext context;
  auto reader = stub_->WatchJob(&context, request);
  pb::JobEvent event;
  for (int i = 0; i < 10; ++i) ASSERT_TRUE(reader->Read(&event));
  const auto t0 = std::chrono::steady_clock::now();
  EXPECT_EQ(server_.Stop(), 0);  // Exits cleanly (status 0) with a stream open.
  EXPECT_LT(std::chrono::steady_clock::now() - t0, std::chrono::seconds(8));
  while (reader->Read(&event)) {
  }
  const grpc::Status s = reader->Finish();
  EXPECT_EQ(s.error_code(), grpc::StatusCode::UNAVAILABLE) << s.error_message();
  server_.Start();
  stub_ = server_.NewStub();
  grpc::ClientContext cancel_context;
  pb::CancelJobRequest cancel;
  cancel.set_name(job.name());
  pb::Job cancelled;
  ASSERT_TRUE(stub_->CancelJob(&cancel_context, cancel, &cancelled).ok());
  EXPECT_EQ(cancelled.state(), pb::JOB_STATE_CANCELLED);
}

}  // namespace
}  // namespace policy_reuse::testing
