// PRQ's policy choice against its formulas: the softmax probabilities, the
// tau schedule, the draw, and what PRQ streams per episode; and the 95 %
// interval of a policy's W.
#include "common/softmax.h"

#include <cmath>
#include <vector>

#include "common/gain_stats.h"
#include "common/office.h"
#include "common/prq.h"
#include "common/reuse_method.h"
#include "gtest/gtest.h"
#include "tests/core/test_util.h"

namespace policy_reuse {
namespace {

TEST(SoftmaxTest, ProbabilitiesFollowTheFormula) {
  const std::vector<double> w = {0.0, 0.05, 0.2, 0.17, 0.01};
  for (const double tau : {0.0, 0.05, 1.0, 10.0, 37.5, 100.0}) {
    std::vector<double> p;
    SoftmaxProbabilities(w, tau, p);
    ASSERT_EQ(p.size(), w.size());
    double total = 0;
    for (const double x : w) total += std::exp(tau * x);
    for (size_t j = 0; j < w.size(); ++j) {
      EXPECT_NEAR(p[j], std::exp(tau * w[j]) / total, 1e-12) << "tau " << tau << " j " << j;
    }
  }
}

TEST(SoftmaxTest, TauZeroIsUniformAndHugeTauIsGreedyWithoutOverflow) {
  std::vector<double> p;
  SoftmaxProbabilities(std::vector<double>{0.3, 0.1, 0.2}, 0.0, p);
  for (const double x : p) EXPECT_DOUBLE_EQ(x, 1.0 / 3);
  SoftmaxProbabilities(std::vector<double>{0.3, 0.1, 0.2}, 1e6, p);
  EXPECT_DOUBLE_EQ(p[0], 1.0);
  EXPECT_EQ(p[1], 0.0);
  EXPECT_FALSE(std::isnan(p[2]));
  SoftmaxProbabilities(std::vector<double>{}, 1.0, p);
  EXPECT_TRUE(p.empty());
}

TEST(SoftmaxTest, TauScheduleIsLinearFromZeroByDefault) {
  const TauSchedule tau;
  EXPECT_EQ(tau.At(0), 0.0);
  EXPECT_DOUBLE_EQ(tau.At(1), 0.05);
  EXPECT_DOUBLE_EQ(tau.At(2000), 100.0);
  const TauSchedule other{2.0, 0.5};
  EXPECT_DOUBLE_EQ(other.At(10), 7.0);
}

TEST(SoftmaxTest, DrawIndexFollowsTheProbabilities) {
  const std::vector<double> p = {0.1, 0.0, 0.6, 0.3};
  std::vector<long> counts(p.size(), 0);
  Rng rng = MakeRng(7, 0);
  for (int k = 0; k < 100000; ++k) ++counts[DrawIndex(p, rng)];
  EXPECT_EQ(counts[1], 0);
  EXPECT_LT(testing::ChiSquare(counts, p),
            testing::ChiSquareCritical(testing::DegreesOfFreedom(p)));
}

// Records what PRQ streams, and checks each episode's probabilities
// against the softmax of the W streamed after the previous episode.
class PrqRecorder final : public MethodObserver {
 public:
  bool OnTrial(const MethodTrial& t) override {
    const std::vector<double> probabilities(t.probabilities.begin(), t.probabilities.end());
    double sum = 0;
    for (size_t j = 0; j < probabilities.size(); ++j) {
      const double expected =
          std::exp(0.05 * t.trial * previous_w_[j]) / Denominator(0.05 * t.trial);
      EXPECT_NEAR(probabilities[j], expected, 1e-12) << "trial " << t.trial << " j " << j;
      sum += probabilities[j];
    }
    EXPECT_NEAR(sum, 1.0, 1e-12);
    // What a listener stores instead (MethodTrial::tau, ::live) gives the
    // same probabilities, bit for bit.
    EXPECT_EQ(t.tau, 0.05 * t.trial);
    EXPECT_EQ(std::vector<int>(t.live.begin(), t.live.end()), (std::vector<int>{0, 1, 2}));
    std::vector<double> live_w;
    for (const int slot : t.live) live_w.push_back(previous_w_[slot]);
    std::vector<double> recomputed;
    SoftmaxProbabilities(live_w, t.tau, recomputed);
    EXPECT_EQ(recomputed, probabilities) << "trial " << t.trial;
    // W of the policy that acted is the mean of its episodes' gains.
    const size_t slot = t.policy == kNewPolicy ? t.w.size() - 1 : t.policy;
    gains_[slot] += t.outcome.gain;
    ++count_[slot];
    EXPECT_DOUBLE_EQ(t.w[slot], gains_[slot] / count_[slot]);
    previous_w_.assign(t.w.begin(), t.w.end());
    ++trials_;
    return true;
  }
  double Denominator(double tau) const {
    double d = 0;
    for (const double w : previous_w_) d += std::exp(tau * w);
    return d;
  }
  std::vector<double> previous_w_ = std::vector<double>(3, 0.0);
  std::vector<double> gains_ = std::vector<double>(3, 0.0);
  std::vector<int> count_ = std::vector<int>(3, 0);
  int trials_ = 0;
};

TEST(SoftmaxTest, PrqStreamsTheSoftmaxOfItsWWithTauGrowingPerEpisode) {
  Environment env = *Environment::Create(OfficeMap(), OfficeTaskOmega());
  // Two candidate tables: one that leads nowhere in particular, one greedy
  // toward nothing (all zero: ties everywhere).
  QTable a(env.num_states());
  QTable b(env.num_states());
  Rng fill = MakeRng(3, 0);
  for (double& v : a.mutable_values()) v = UniformUnit(fill);
  MethodConfig config;
  config.kind = MethodKind::kPrq;
  config.selection_trials = 0;
  config.reuse_trials = 600;
  auto method = MakeMethod(config);
  ASSERT_TRUE(method.ok()) << method.status();
  PrqRecorder recorder;
  Rng rng = MakeRng(4, 0);
  auto result = (*method)->Run(env, {&a, &b}, rng, &recorder);
  ASSERT_TRUE(result.ok()) << result.status();
  EXPECT_EQ(recorder.trials_, 600);
  int total = 0;
  for (const PolicyReport& c : result->candidates) total += c.trials;
  EXPECT_EQ(total + result->new_policy.trials, 600);
}

TEST(GainStatsTest, StudentQuantilesAndInterval) {
  EXPECT_NEAR(StudentT975(1), 12.706, 1e-3);
  EXPECT_NEAR(StudentT975(10), 2.228, 1e-3);
  EXPECT_NEAR(StudentT975(30), 2.042, 1e-3);
  EXPECT_NEAR(StudentT975(40), 2.021, 1e-3);
  EXPECT_NEAR(StudentT975(60), 2.000, 1e-3);
  EXPECT_NEAR(StudentT975(120), 1.980, 1e-3);
  EXPECT_NEAR(StudentT975(10'000'000), 1.960, 1e-3);
  for (int dof = 31; dof < 2000; ++dof) EXPECT_LT(StudentT975(dof), StudentT975(dof - 1));

  GainStats s;
  EXPECT_EQ(s.mean(), 0.0);
  EXPECT_EQ(s.Interval95().low, 0.0);
  EXPECT_EQ(s.Interval95().high, 1.0);
  const std::vector<double> gains = {0.2, 0.4, 0.3, 0.0, 0.5, 0.35};
  double sum = 0;
  for (const double g : gains) {
    s.Add(g);
    sum += g;
  }
  const double mean = sum / gains.size();
  double ss = 0;
  for (const double g : gains) ss += (g - mean) * (g - mean);
  const double sd = std::sqrt(ss / (gains.size() - 1));
  EXPECT_NEAR(s.mean(), mean, 1e-15);
  EXPECT_NEAR(s.stddev(), sd, 1e-12);
  const double half = 2.570582 * sd / std::sqrt(6.0);
  EXPECT_NEAR(s.Interval95().low, mean - half, 1e-9);
  EXPECT_NEAR(s.Interval95().high, mean + half, 1e-9);
  // Clamped to [0, 1].
  GainStats wide;
  wide.Add(0.0);
  wide.Add(1.0);
  EXPECT_EQ(wide.Interval95().low, 0.0);
  EXPECT_EQ(wide.Interval95().high, 1.0);
}

}  // namespace
}  // namespace policy_reuse
