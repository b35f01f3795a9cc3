// A resumed job cancelled before it has caught up with its stored events
// must still end with its CANCELLED event (issue 6, section 1).
//
// DISABLED: it fails today. server/job_runner.cc's EventSink numbers a
// resumed job's events from 2 again and drops those already stored, so a
// terminal event emitted while the job is still regenerating gets a taken
// sequence and is dropped with them: the stored stream ends with a trial
// event and watchers close OK with no terminal event. Enable it with the fix
// (next sequence = max(next, last stored + 1) before the terminal event).
#include "gtest/gtest.h"
#include "tests/service/test_util.h"

namespace policy_reuse::testing {
namespace {

class ResumeCancelTest : public ServiceTest {
 protected:
  ResumeCancelTest() : ServiceTest({"--workers=1"}) {}
};

TEST_F(ResumeCancelTest, DISABLED_CancelDuringCatchUpKeepsTheTerminalEvent) {
  // gamma 0, H = 1000: trials stay near H steps, so regenerating thousands
  // of stored events after the restart takes long enough to cancel within.
  pb::JobSpec spec = OfficeSpec(20, 4, 41);
  spec.set_from_scratch(true);
  spec.mutable_total_trials()->set_value(1000000);
  spec.mutable_gamma()->set_value(0);
  spec.mutable_horizon()->set_value(1000);
  const pb::Job job = Submit(*stub_, spec);
  const WatchResult before = Watch(*stub_, job.name(), 0, 5000);
  ASSERT_EQ(before.events.size(), 5000u);
  server_.Kill();
  server_.Start();
  stub_ = server_.NewStub();
  {
    grpc::ClientContext context;
    pb::CancelJobRequest request;
    request.set_name(job.name());
    pb::Job response;
    ASSERT_TRUE(stub_->CancelJob(&context, request, &response).ok());
  }
  WaitForState(*stub_, job.name(), pb::CANCELLED);
  const WatchResult all = Watch(*stub_, job.name());
  ASSERT_TRUE(all.status.ok()) << all.status.error_message();
  ExpectGapless(all.events);
  ASSERT_FALSE(all.events.empty());
  EXPECT_EQ(all.events.back().state_change().state(), pb::CANCELLED)
      << "the stored stream ends with: " << all.events.back().ShortDebugString();
}

}  // namespace
}  // namespace policy_reuse::testing
