// The slow-by-construction reuse job: gamma 0 and H = 1000 (the greedy
// policy stays a random walk, so trials run near H steps), reusing converged
// office policies. Run under ASan (deploy/sanitize.sh asan) as well as in
// the normal suite: a crash was reported with such a job.
#include "gtest/gtest.h"
#include "tests/service/test_util.h"

namespace policy_reuse::testing {
namespace {

class SlowReuseTest : public ServiceTest {
 protected:
  SlowReuseTest() : ServiceTest({"--workers=1"}) {}

  pb::JobSpec SlowSpec(int total_trials, uint64_t seed) {
    pb::JobSpec spec = OfficeSpec(12, 15, seed);
    spec.mutable_gamma()->set_value(0);
    spec.mutable_horizon()->set_value(1000);
    spec.mutable_total_trials()->set_value(total_trials);
    for (int i = 1; i <= 4; ++i) spec.add_candidate_policies("policies/omega" + std::to_string(i));
    return spec;
  }

  pb::Job Cancel(const std::string& job) {
    grpc::ClientContext context;
    pb::CancelJobRequest request;
    request.set_name(job);
    pb::Job response;
    const grpc::Status s = stub_->CancelJob(&context, request, &response);
    EXPECT_TRUE(s.ok()) << s.error_message();
    return response;
  }
};

TEST_F(SlowReuseTest, RunsToTheEnd) {
  ImportOfficeLibrary(*stub_);
  const pb::Job job = Submit(*stub_, SlowSpec(400, 31));
  const pb::Job done = WaitForState(*stub_, job.name(), pb::JOB_STATE_SUCCEEDED);
  EXPECT_EQ(done.result().scores_size(), 4);
  const WatchResult all = Watch(*stub_, job.name());
  ASSERT_TRUE(all.status.ok()) << all.status.error_message();
  ExpectGapless(all.events);
  EXPECT_EQ(CountTrialEvents(all.events), 400);
}

TEST_F(SlowReuseTest, SurvivesRestartAndCancel) {
  ImportOfficeLibrary(*stub_);
  const pb::Job job = Submit(*stub_, SlowSpec(1000000, 32));
  const WatchResult before = Watch(*stub_, job.name(), 0, 300);
  ASSERT_EQ(before.events.size(), 300u);
  Restart();
  const WatchResult more = Watch(*stub_, job.name(), before.events.back().sequence(), 50);
  ASSERT_EQ(more.events.size(), 50u);
  ExpectGapless(more.events, before.events.back().sequence());
  Cancel(job.name());
  const pb::Job ended = WaitForState(*stub_, job.name(), pb::JOB_STATE_CANCELLED);
  EXPECT_EQ(ended.restarts(), 1);
  const WatchResult all = Watch(*stub_, job.name());
  ASSERT_TRUE(all.status.ok()) << all.status.error_message();
  ExpectGapless(all.events);
}

TEST_F(SlowReuseTest, SurvivesACrash) {
  ImportOfficeLibrary(*stub_);
  const pb::Job job = Submit(*stub_, SlowSpec(1000000, 33));
  const WatchResult before = Watch(*stub_, job.name(), 0, 300);
  ASSERT_EQ(before.events.size(), 300u);
  server_.Kill();
  server_.Start();
  stub_ = server_.NewStub();
  const WatchResult more = Watch(*stub_, job.name(), before.events.back().sequence(), 50);
  ASSERT_EQ(more.events.size(), 50u);
  ExpectGapless(more.events, before.events.back().sequence());
  Cancel(job.name());
  WaitForState(*stub_, job.name(), pb::JOB_STATE_CANCELLED);
}

}  // namespace
}  // namespace policy_reuse::testing
