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
};

TEST_F(SlowReuseTest, RunsToTheEnd) {
  ImportOfficeLibrary(*stub_);
  const pb::Job job = Submit(*stub_, SlowReuseSpec(400, 31));
  const pb::Job done = WaitForState(*stub_, job.name(), pb::JOB_STATE_SUCCEEDED);
  EXPECT_EQ(done.result().scores_size(), 4);
  const WatchResult all = Watch(*stub_, job.name());
  ASSERT_TRUE(all.status.ok()) << all.status.error_message();
  ExpectGapless(all.events);
  EXPECT_EQ(CountTrialEvents(all.events), 400);
}

TEST_F(SlowReuseTest, SurvivesRestartAndCancel) {
  ImportOfficeLibrary(*stub_);
  const pb::Job job = Submit(*stub_, SlowReuseSpec(1000000, 32));
  const WatchResult before = Watch(*stub_, job.name(), 0, 300);
  ASSERT_EQ(before.events.size(), 300u);
  Restart();
  const WatchResult more = Watch(*stub_, job.name(), before.events.back().sequence(), 50);
  ASSERT_EQ(more.events.size(), 50u);
  ExpectGapless(more.events, before.events.back().sequence());
  ASSERT_TRUE(Cancel(*stub_, job.name()).ok());
  const pb::Job ended = WaitForState(*stub_, job.name(), pb::JOB_STATE_CANCELLED);
  EXPECT_EQ(ended.restarts(), 1);
  const WatchResult all = Watch(*stub_, job.name());
  ASSERT_TRUE(all.status.ok()) << all.status.error_message();
  ExpectGapless(all.events);
}

TEST_F(SlowReuseTest, SurvivesACrash) {
  ImportOfficeLibrary(*stub_);
  const pb::Job job = Submit(*stub_, SlowReuseSpec(1000000, 33));
  const WatchResult before = Watch(*stub_, job.name(), 0, 300);
  ASSERT_EQ(before.events.size(), 300u);
  server_.Kill();
  server_.Start();
  stub_ = server_.NewStub();
  const WatchResult more = Watch(*stub_, job.name(), before.events.back().sequence(), 50);
  ASSERT_EQ(more.events.size(), 50u);
  ExpectGapless(more.events, before.events.back().sequence());
  ASSERT_TRUE(Cancel(*stub_, job.name()).ok());
  WaitForState(*stub_, job.name(), pb::JOB_STATE_CANCELLED);
}

}  // namespace
}  // namespace policy_reuse::testing
