// CancelJob: a running job stops between trials and ends CANCELLED with no
// policy added; a queued one is cancelled at once; a finished one refuses.
#include "gtest/gtest.h"
#include "tests/service/test_util.h"

namespace policy_reuse::testing {
namespace {

class CancelTest : public ServiceTest {
 protected:
  CancelTest() : ServiceTest({"--workers=1"}) {}
};

TEST_F(CancelTest, RunningAndQueuedJobsEndCancelled) {
  pb::JobSpec long_spec = OfficeSpec(12, 15);
  long_spec.mutable_total_trials()->set_value(1000000);
  const pb::Job running = Submit(*stub_, long_spec);
  const pb::Job queued = Submit(*stub_, OfficeSpec(12, 15));  // One worker: waits.

  // Wait until the first job is really learning.
  const WatchResult started = Watch(*stub_, running.name(), 0, 50);
  ASSERT_EQ(started.events.size(), 50u);
  EXPECT_EQ(CountTrialEvents(started.events), 48);

  pb::Job q;
  grpc::Status status = Cancel(*stub_, queued.name(), &q);
  ASSERT_TRUE(status.ok()) << status.error_message();
  EXPECT_EQ(q.state(), pb::JOB_STATE_CANCELLED);

  pb::Job r;
  status = Cancel(*stub_, running.name(), &r);
  ASSERT_TRUE(status.ok()) << status.error_message();
  EXPECT_EQ(r.state(), pb::JOB_STATE_CANCELLED);
  EXPECT_LT(r.progress().trials_done(), 1000000);
  EXPECT_FALSE(r.has_result() && !r.result().learned_policy().empty());
  EXPECT_EQ(PolicyCount(*stub_), 0);

  const WatchResult all = Watch(*stub_, running.name());
  ASSERT_TRUE(all.status.ok());
  ExpectGapless(all.events);
  EXPECT_EQ(all.events.back().state_change().state(), pb::JOB_STATE_CANCELLED);
  const WatchResult queued_events = Watch(*stub_, queued.name());
  ASSERT_EQ(queued_events.events.size(), 2u);
  EXPECT_EQ(queued_events.events[1].state_change().state(), pb::JOB_STATE_CANCELLED);

  // Ended jobs cannot be cancelled again.
  status = Cancel(*stub_, running.name());
  EXPECT_EQ(status.error_code(), grpc::StatusCode::FAILED_PRECONDITION);
  EXPECT_NE(status.error_message().find("CANCELLED"), std::string::npos);
  status = Cancel(*stub_, "jobs/12345");
  EXPECT_EQ(status.error_code(), grpc::StatusCode::NOT_FOUND);
}

TEST_F(CancelTest, OnlyEndedJobsCanBeDeleted) {
  pb::JobSpec long_spec = OfficeSpec(12, 15);
  long_spec.mutable_total_trials()->set_value(1000000);
  const pb::Job running = Submit(*stub_, long_spec);
  const auto remove = [&](const std::string& name) {
    grpc::ClientContext context;
    pb::DeleteJobRequest request;
    request.set_name(name);
    google::protobuf::Empty out;
    return stub_->DeleteJob(&context, request, &out);
  };
  const grpc::Status busy = remove(running.name());
  EXPECT_EQ(busy.error_code(), grpc::StatusCode::FAILED_PRECONDITION);
  EXPECT_NE(busy.error_message().find("cancel it"), std::string::npos);
  ASSERT_TRUE(Cancel(*stub_, running.name()).ok());
  EXPECT_TRUE(remove(running.name()).ok());
  EXPECT_EQ(remove(running.name()).error_code(), grpc::StatusCode::NOT_FOUND);
  EXPECT_EQ(remove("jobs/x").error_code(), grpc::StatusCode::INVALID_ARGUMENT);
}

}  // namespace
}  // namespace policy_reuse::testing
