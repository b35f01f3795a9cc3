// CurveBuilder in-process: a million trials fold into the asked buckets,
// keeping every bucket's extremes.
#include "server/http/curve.h"

#include "gtest/gtest.h"

namespace policy_reuse::server::http {
namespace {

namespace pb = policyreuse::v1;

pb::JobEvent Trial(int trial, int total, double gain, pb::Phase phase) {
  pb::JobEvent e;
  e.set_sequence(trial + 2);
  pb::TrialEvent* t = e.mutable_trial();
  t->set_trial(trial);
  t->set_total_trials(total);
  t->set_gain(gain);
  t->set_average_gain(gain / 2);
  t->set_phase(phase);
  return e;
}

TEST(CurveTest, AMillionTrialsFoldIntoAThousandBuckets) {
  constexpr int kTrials = 1000000;
  CurveBuilder builder(1000);
  pb::JobEvent scored;
  scored.mutable_candidate_scored()->set_policy("policies/omega4");
  scored.mutable_candidate_scored()->set_similarity(0.25);
  builder.Add(scored);
  for (int i = 1; i <= kTrials; ++i) {
    // One spike per bucket, at its 7th trial.
    const double gain = i % 1000 == 7 ? 1.0 : (i % 1000 == 8 ? -1.0 : 0.5);
    builder.Add(Trial(i, kTrials, gain, i <= 1500 ? pb::PHASE_SELECTION : pb::PHASE_REUSE));
  }
  const Curve& curve = builder.curve();
  ASSERT_EQ(curve.buckets.size(), 1000u);
  EXPECT_EQ(curve.trials, kTrials);
  EXPECT_EQ(curve.selection_end, 1500);
  ASSERT_EQ(curve.scores.size(), 1u);
  for (size_t i = 0; i < curve.buckets.size(); ++i) {
    const CurveBucket& b = curve.buckets[i];
    ASSERT_EQ(b.first_trial, static_cast<int>(i * 1000 + 1));
    ASSERT_EQ(b.last_trial, static_cast<int>(i * 1000 + 1000));
    ASSERT_EQ(b.max_gain, 1.0);
    ASSERT_EQ(b.min_gain, -1.0);
    ASSERT_NEAR(b.mean_gain, 0.499, 1e-9);  // 998 trials of 0.5, one of 1, one of -1.
  }
  EXPECT_EQ(curve.buckets[0].phase, pb::PHASE_SELECTION);
  EXPECT_EQ(curve.buckets[1].phase, pb::PHASE_REUSE);
  const std::string json = CurveToJson(curve);
  EXPECT_LT(json.size(), 100000u);  // Small enough to redraw every second.
}

TEST(CurveTest, FewerTrialsThanBucketsGiveOneBucketATrial) {
  CurveBuilder builder(1000);
  for (int i = 1; i <= 10; ++i) builder.Add(Trial(i, 10, i, pb::PHASE_SCRATCH));
  ASSERT_EQ(builder.curve().buckets.size(), 10u);
  EXPECT_EQ(builder.curve().buckets[9].max_gain, 10);
}

}  // namespace
}  // namespace policy_reuse::server::http
