// Exploration strategies: action distributions against their formulas,
// schedules, pi-reuse's probabilities (paper, Figure 1), validation.
#include "common/exploration.h"

#include <cmath>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "common/q_table.h"
#include "common/random.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/core/test_util.h"

namespace policy_reuse {
namespace {

using ::policy_reuse::testing::ChiSquare;
using ::policy_reuse::testing::ChiSquareCritical;
using ::policy_reuse::testing::DegreesOfFreedom;
using ::testing::HasSubstr;

constexpr int kDraws = 40000;
const double kNaN = std::numeric_limits<double>::quiet_NaN();
const double kInf = std::numeric_limits<double>::infinity();

std::unique_ptr<Explorer> Make(const StrategySpec& spec, const QTable* past = nullptr,
                               int num_states = 0) {
  auto e = MakeExplorer(spec, past, num_states);
  EXPECT_TRUE(e.ok()) << e.status();
  return *std::move(e);
}

// A table with one state (and `extra` more, all zero) whose row is `row`.
QTable OneRow(std::vector<double> row, int extra = 0) {
  QTable q(1 + extra);
  for (int a = 0; a < kNumActions; ++a) q.at(0, a) = row[a];
  return q;
}

// Action counts of `draws` choices in state 0 during trial `trial`.
std::vector<long> Sample(Explorer& e, const QTable& q, int trial, uint64_t seed,
                         int draws = kDraws) {
  Rng rng = MakeRng(seed, 0);
  std::vector<long> counts(kNumActions, 0);
  e.BeginTrial(trial);
  for (int i = 0; i < draws; ++i) ++counts[e.Choose(q, 0, rng)];
  return counts;
}

void ExpectDistribution(const std::vector<long>& counts, const std::vector<double>& p,
                        const std::string& what) {
  const int dof = DegreesOfFreedom(p);
  if (dof == 0) {
    // A certain outcome: every draw must be it.
    for (int a = 0; a < kNumActions; ++a) {
      if (p[a] == 0) {
        EXPECT_EQ(counts[a], 0) << what << " action " << a;
      }
    }
    return;
  }
  const double chi2 = ChiSquare(counts, p);
  EXPECT_LT(chi2, ChiSquareCritical(dof))
      << what << ": counts " << counts[0] << " " << counts[1] << " " << counts[2] << " "
      << counts[3] << " vs p " << p[0] << " " << p[1] << " " << p[2] << " " << p[3];
}

// ----------------------------------------------------------- strategies

TEST(RandomExplorerTest, IsUniform) {
  auto e = Make(PaperStrategy(StrategyKind::kRandom));
  const QTable q = OneRow({5, 0, 0, 0});  // Ignores Q.
  ExpectDistribution(Sample(*e, q, 0, 1), {0.25, 0.25, 0.25, 0.25}, "random");
  ExpectDistribution(Sample(*e, q, 1000, 2), {0.25, 0.25, 0.25, 0.25}, "random later");
}

TEST(RandomExplorerTest, ChiSquareDetectsBias) {
  // The frequency check used in this file has power: a 2% bias is caught.
  auto e = Make(PaperStrategy(StrategyKind::kRandom));
  const std::vector<long> counts = Sample(*e, OneRow({0, 0, 0, 0}), 0, 3);
  EXPECT_GT(ChiSquare(counts, {0.27, 0.25, 0.25, 0.23}), ChiSquareCritical(3));
}

TEST(GreedyExplorerTest, PicksArgmax) {
  auto e = Make(PaperStrategy(StrategyKind::kGreedy));
  ExpectDistribution(Sample(*e, OneRow({0.1, 0.7, -2, 0.69}), 0, 4), {0, 1, 0, 0}, "unique");
  ExpectDistribution(Sample(*e, OneRow({-1, -3, -0.5, -2}), 0, 5), {0, 0, 1, 0}, "negative");
}

TEST(GreedyExplorerTest, BreaksTiesUniformly) {
  auto e = Make(PaperStrategy(StrategyKind::kGreedy));
  ExpectDistribution(Sample(*e, OneRow({0.5, 0.1, 0.5, 0.2}), 0, 6), {0.5, 0, 0.5, 0}, "two");
  ExpectDistribution(Sample(*e, OneRow({1, 1, 0, 1}), 0, 7), {1.0 / 3, 1.0 / 3, 0, 1.0 / 3},
                     "three");
  ExpectDistribution(Sample(*e, OneRow({0, 0, 0, 0}), 0, 8), {0.25, 0.25, 0.25, 0.25}, "all");
}

TEST(QTableTest, GreedyMaskAndDeterministicGreedyActions) {
  QTable q(3);
  q.at(0, 2) = 1;
  q.at(1, 1) = q.at(1, 3) = 2;
  EXPECT_EQ(q.GreedyMask(0), 0b0100);
  EXPECT_EQ(q.GreedyMask(1), 0b1010);
  EXPECT_EQ(q.GreedyMask(2), 0b1111);
  EXPECT_EQ(q.MaxValue(1), 2);
  EXPECT_EQ(q.GreedyActions(), (std::vector<Action>{kSouth, kEast, kNorth}));
}

// A row whose maximum is NaN (NaN in the first entry makes MaxValue NaN) has
// no greedy mask; GreedyActions must still give a real action, or
// EncodeQTableJson would index past its letters.
TEST(QTableTest, NaNRowHasValidGreedyAction) {
  QTable q(2);
  q.at(0, 0) = kNaN;
  q.at(0, 2) = 1.0;
  const std::vector<Action> actions = q.GreedyActions();
  ASSERT_EQ(actions.size(), 2u);
  EXPECT_GE(actions[0], 0);
  EXPECT_LT(actions[0], kNumActions);
  // The randomized greedy choice is already safe.
  Rng rng = MakeRng(1, 0);
  const Action a = q.GreedyAction(0, rng);
  EXPECT_GE(a, 0);
  EXPECT_LT(a, kNumActions);
}

// P(greedy action) = eps + (1 - eps) / 4 with eps the schedule at the trial.
std::vector<double> EpsilonGreedyProbabilities(double eps, std::vector<int> greedy) {
  std::vector<double> p(kNumActions, (1 - eps) / kNumActions);
  for (int a : greedy) p[a] += eps / greedy.size();
  return p;
}

TEST(EpsilonGreedyExplorerTest, FollowsPaperScheduleAtGivenTrial) {
  auto e = Make(PaperStrategy(StrategyKind::kEpsilonGreedy));
  const QTable q = OneRow({0.1, 0.2, 0.9, 0.3});
  int seed = 10;
  for (const int trial : {0, 1, 400, 1000, 1500, 2000, 5000}) {
    const double eps = std::min(1.0, 0.0005 * trial);
    ExpectDistribution(Sample(*e, q, trial, seed++), EpsilonGreedyProbabilities(eps, {2}),
                       "trial " + std::to_string(trial));
  }
}

TEST(EpsilonGreedyExplorerTest, GreedyPartBreaksTies) {
  StrategySpec spec = PaperStrategy(StrategyKind::kEpsilonGreedy);
  spec.epsilon = {0.5, 0.0, 0.0, 1.0};
  auto e = Make(spec);
  ExpectDistribution(Sample(*e, OneRow({0.4, 0.1, 0.4, 0.0}), 0, 20),
                     EpsilonGreedyProbabilities(0.5, {0, 2}), "ties");
}

TEST(EpsilonGreedyExplorerTest, UsesTrialOfLastBeginTrial) {
  // The schedule is re-read at every BeginTrial, also when going back.
  auto e = Make(PaperStrategy(StrategyKind::kEpsilonGreedy));
  const QTable q = OneRow({0, 1, 0, 0});
  ExpectDistribution(Sample(*e, q, 2000, 21, 2000), {0, 1, 0, 0}, "trial 2000");
  ExpectDistribution(Sample(*e, q, 0, 22), {0.25, 0.25, 0.25, 0.25}, "trial 0 again");
}

std::vector<double> BoltzmannProbabilities(double tau, const std::vector<double>& q) {
  std::vector<double> p(kNumActions);
  double total = 0;
  for (int a = 0; a < kNumActions; ++a) total += p[a] = std::exp(tau * q[a]);
  for (double& v : p) v /= total;
  return p;
}

TEST(BoltzmannExplorerTest, ProbabilityProportionalToExpTauQ) {
  const std::vector<double> row = {0.1, 0.3, 0.0, -0.2};
  const QTable q = OneRow(row);
  // Paper schedule: tau = 0 + 5 per trial.
  auto e = Make(PaperStrategy(StrategyKind::kBoltzmann));
  int seed = 30;
  for (const int trial : {0, 1, 2, 4}) {
    ExpectDistribution(Sample(*e, q, trial, seed++), BoltzmannProbabilities(5.0 * trial, row),
                       "trial " + std::to_string(trial));
  }
  // A constant tau.
  StrategySpec spec = PaperStrategy(StrategyKind::kBoltzmann);
  spec.tau = {2.5, 0.0, 0.0, 1e300};
  auto constant = Make(spec);
  ExpectDistribution(Sample(*constant, q, 7, seed++), BoltzmannProbabilities(2.5, row), "2.5");
}

TEST(BoltzmannExplorerTest, LargeTauAndValuesDoNotOverflow) {
  // exp(10 * 1000) overflows; the explorer must still give the limit.
  const std::vector<double> row = {1000, 999.9, 0, -1000};
  StrategySpec spec = PaperStrategy(StrategyKind::kBoltzmann);
  spec.tau = {10, 0, 0, 1e300};
  auto e = Make(spec);
  const double p1 = std::exp(-1.0) / (1 + std::exp(-1.0));
  ExpectDistribution(Sample(*e, OneRow(row), 0, 40), {1 - p1, p1, 0, 0}, "large");
  // Paper schedule far into learning: tau = 5 * 10000 is effectively greedy.
  auto paper = Make(PaperStrategy(StrategyKind::kBoltzmann));
  ExpectDistribution(Sample(*paper, OneRow({0.2, 0.25, 0.1, 0}), 10000, 41), {0, 1, 0, 0},
                     "greedy limit");
}

// -------------------------------------------------------------- schedule

TEST(ScheduleTest, LinearAndClamped) {
  const Schedule paper_eps = PaperStrategy(StrategyKind::kEpsilonGreedy).epsilon;
  EXPECT_EQ(paper_eps.At(0), 0.0);
  EXPECT_DOUBLE_EQ(paper_eps.At(1), 0.0005);
  EXPECT_DOUBLE_EQ(paper_eps.At(1000), 0.5);
  EXPECT_EQ(paper_eps.At(2000), 1.0);
  EXPECT_EQ(paper_eps.At(2001), 1.0);
  EXPECT_EQ(paper_eps.At(1000000), 1.0);
  const Schedule rising{-1.0, 0.5, 0.0, 1.0};
  EXPECT_EQ(rising.At(0), 0.0);
  EXPECT_EQ(rising.At(2), 0.0);
  EXPECT_EQ(rising.At(3), 0.5);
  EXPECT_EQ(rising.At(10), 1.0);
  const Schedule falling{1.0, -0.125, 0.25, 0.75};
  EXPECT_EQ(falling.At(0), 0.75);
  EXPECT_EQ(falling.At(2), 0.75);
  EXPECT_EQ(falling.At(4), 0.5);
  EXPECT_EQ(falling.At(100), 0.25);
  const Schedule paper_tau = PaperStrategy(StrategyKind::kBoltzmann).tau;
  EXPECT_EQ(paper_tau.At(0), 0.0);
  EXPECT_EQ(paper_tau.At(3), 15.0);
  EXPECT_EQ(paper_tau.At(2000), 10000.0);
}

TEST(StrategySpecTest, PaperSettings) {
  const StrategySpec eps = PaperStrategy(StrategyKind::kEpsilonGreedy);
  EXPECT_EQ(eps.kind, StrategyKind::kEpsilonGreedy);
  EXPECT_EQ(eps.epsilon.start, 0.0);
  EXPECT_EQ(eps.epsilon.step, 0.0005);
  const StrategySpec tau = PaperStrategy(StrategyKind::kBoltzmann);
  EXPECT_EQ(tau.tau.start, 0.0);
  EXPECT_EQ(tau.tau.step, 5.0);
  const StrategySpec reuse = PaperStrategy(StrategyKind::kPiReuse);
  EXPECT_EQ(reuse.kind, StrategyKind::kPiReuse);
  EXPECT_EQ(reuse.psi, 1.0);
  EXPECT_EQ(reuse.upsilon, 0.95);
  EXPECT_EQ(DescribeStrategy(eps), "epsilon-greedy(0+0.0005/trial)");
  EXPECT_EQ(DescribeStrategy(tau), "boltzmann(0+5/trial)");
  EXPECT_EQ(DescribeStrategy(reuse), "pi-reuse(psi=1, upsilon=0.95)");
  EXPECT_EQ(DescribeStrategy(PaperStrategy(StrategyKind::kRandom)), "random");
}

TEST(StrategyKindTest, ParseAndNameRoundTrip) {
  for (const StrategyKind k :
       {StrategyKind::kRandom, StrategyKind::kGreedy, StrategyKind::kEpsilonGreedy,
        StrategyKind::kBoltzmann, StrategyKind::kPiReuse}) {
    auto parsed = ParseStrategyKind(StrategyKindName(k));
    ASSERT_TRUE(parsed.ok()) << StrategyKindName(k);
    EXPECT_EQ(*parsed, k);
  }
  EXPECT_EQ(StrategyKindName(StrategyKind::kEpsilonGreedy), "epsilon-greedy");
  EXPECT_EQ(StrategyKindName(StrategyKind::kPiReuse), "pi-reuse");
  for (const char* bad : {"softmax", "", "epsilon_greedy", "pi-reuse "}) {
    auto parsed = ParseStrategyKind(bad);
    ASSERT_FALSE(parsed.ok()) << bad;
    EXPECT_EQ(parsed.status().code(), absl::StatusCode::kInvalidArgument);
    EXPECT_THAT(std::string(parsed.status().message()),
                HasSubstr("expected random, greedy, epsilon-greedy, boltzmann or pi-reuse"));
  }
  EXPECT_THAT(std::string(ParseStrategyKind("softmax").status().message()), HasSubstr("'softmax'"));
}

// ------------------------------------------------------------ validation

void ExpectMakeFails(const StrategySpec& spec, const QTable* past, int num_states,
                     absl::string_view message_part) {
  auto e = MakeExplorer(spec, past, num_states);
  ASSERT_FALSE(e.ok()) << message_part;
  EXPECT_EQ(e.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(std::string(e.status().message()), HasSubstr(std::string(message_part)));
}

TEST(MakeExplorerTest, RejectsPiReuseParametersOutOfRange) {
  const QTable past(10);
  StrategySpec spec = PaperStrategy(StrategyKind::kPiReuse);
  for (const double bad : {-0.1, 1.1, kNaN, kInf}) {
    spec.psi = bad;
    ExpectMakeFails(spec, &past, 10, "psi");
  }
  spec.psi = 1.0;
  for (const double bad : {-0.01, 1.01, kNaN}) {
    spec.upsilon = bad;
    ExpectMakeFails(spec, &past, 10, "upsilon");
  }
  spec.psi = 1.1;
  ExpectMakeFails(spec, &past, 10, "must be in [0, 1]");
  // The ends of the range are fine.
  for (const double ok : {0.0, 1.0}) {
    spec.psi = spec.upsilon = ok;
    EXPECT_TRUE(MakeExplorer(spec, &past, 10).ok()) << ok;
  }
}

TEST(MakeExplorerTest, RejectsPiReuseWithoutPastPolicy) {
  ExpectMakeFails(PaperStrategy(StrategyKind::kPiReuse), nullptr, 10, "needs a past policy");
}

TEST(MakeExplorerTest, RejectsPastPolicyOfWrongSize) {
  const QTable past(10);
  ExpectMakeFails(PaperStrategy(StrategyKind::kPiReuse), &past, 504,
                  "past policy has 10 states but the domain has 504");
}

TEST(MakeExplorerTest, RejectsBadSchedules) {
  StrategySpec eps = PaperStrategy(StrategyKind::kEpsilonGreedy);
  eps.epsilon.min = -0.1;
  ExpectMakeFails(eps, nullptr, 0, "epsilon schedule must be clamped within [0, 1]");
  eps.epsilon = {0.0, 0.0005, 0.0, 1.5};
  ExpectMakeFails(eps, nullptr, 0, "within [0, 1]");
  eps.epsilon = {kNaN, 0.0005, 0.0, 1.0};
  ExpectMakeFails(eps, nullptr, 0, "epsilon schedule must have finite start and step");
  eps.epsilon = {0.0, kInf, 0.0, 1.0};
  ExpectMakeFails(eps, nullptr, 0, "finite");
  eps.epsilon = {0.0, 0.1, 0.8, 0.2};
  ExpectMakeFails(eps, nullptr, 0, "min <= max");
  StrategySpec tau = PaperStrategy(StrategyKind::kBoltzmann);
  tau.tau.step = kNaN;
  ExpectMakeFails(tau, nullptr, 0, "tau schedule");
  tau.tau = {0, 5, 10, 1};
  ExpectMakeFails(tau, nullptr, 0, "min <= max");
  tau.tau = {0, 5, 0, kNaN};
  ExpectMakeFails(tau, nullptr, 0, "tau schedule");
}

TEST(MakeExplorerTest, AcceptsPaperStrategies) {
  const QTable past(4);
  for (const StrategyKind k :
       {StrategyKind::kRandom, StrategyKind::kGreedy, StrategyKind::kEpsilonGreedy,
        StrategyKind::kBoltzmann, StrategyKind::kPiReuse}) {
    EXPECT_TRUE(MakeExplorer(PaperStrategy(k), &past, 4).ok()) << StrategyKindName(k);
  }
}

// -------------------------------------------------------------- pi-reuse

TEST(PiReuseProbabilitiesTest, MatchesFigureOneFormula) {
  for (const double psi : {1.0, 0.7, 0.3, 0.0}) {
    for (const double upsilon : {0.95, 0.5, 1.0, 0.0}) {
      double psi_h = psi;  // psi_1 = psi, psi_{h+1} = psi_h * upsilon (Table 1).
      for (int h = 1; h <= 100; ++h) {
        const PiReuseProbabilities p = PiReuseProbabilitiesAt(psi, upsilon, h);
        const std::string where = "psi " + std::to_string(psi) + " upsilon " +
                                  std::to_string(upsilon) + " h " + std::to_string(h);
        EXPECT_NEAR(p.past, psi * std::pow(upsilon, h - 1), 1e-15) << where;
        EXPECT_NEAR(p.past, psi_h, 1e-14) << where;
        EXPECT_NEAR(p.greedy, (1 - psi_h) * (1 - psi_h), 1e-14) << where;
        EXPECT_NEAR(p.random, (1 - psi_h) * psi_h, 1e-14) << where;
        EXPECT_NEAR(p.past + p.greedy + p.random, 1.0, 1e-15) << where;
        EXPECT_GE(p.past, 0);
        EXPECT_GE(p.greedy, 0);
        EXPECT_GE(p.random, 0);
        psi_h *= upsilon;
      }
    }
  }
}

TEST(PiReuseProbabilitiesTest, FigureOneShape) {
  // H = 100, psi = 1, upsilon = 0.95: the past policy first, then
  // exploration peaking where psi_h = 1/2 (h = 1 + ln 0.5 / ln 0.95, about
  // 14.5), and the new policy by the end.
  const PiReuseProbabilities first = PiReuseProbabilitiesAt(1.0, 0.95, 1);
  EXPECT_EQ(first.past, 1.0);
  EXPECT_EQ(first.greedy, 0.0);
  EXPECT_EQ(first.random, 0.0);
  int peak = 0;
  double best = -1;
  for (int h = 1; h <= 100; ++h) {
    const PiReuseProbabilities p = PiReuseProbabilitiesAt(1.0, 0.95, h);
    if (h > 1) {
      EXPECT_LT(p.past, PiReuseProbabilitiesAt(1.0, 0.95, h - 1).past);
      EXPECT_GT(p.greedy, PiReuseProbabilitiesAt(1.0, 0.95, h - 1).greedy);
    }
    if (p.random > best) best = p.random, peak = h;
  }
  EXPECT_TRUE(peak == 14 || peak == 15) << peak;
  EXPECT_NEAR(best, 0.25, 0.01);
  const PiReuseProbabilities last = PiReuseProbabilitiesAt(1.0, 0.95, 100);
  EXPECT_GT(last.greedy, 0.98);
  EXPECT_LT(last.past, 0.01);
}

// Action distribution of pi-reuse at step h when the past policy's action is
// `past` and the new policy's greedy action is `greedy`: the random branch
// picks any of the four actions.
std::vector<double> PiReuseActionProbabilities(double psi, double upsilon, int h, int past,
                                               int greedy) {
  const PiReuseProbabilities p = PiReuseProbabilitiesAt(psi, upsilon, h);
  std::vector<double> probs(kNumActions, p.random / kNumActions);
  probs[past] += p.past;
  probs[greedy] += p.greedy;
  return probs;
}

// Runs `trials` trials of `steps` steps in state 0 and counts the actions at
// each step, then checks steps `check` against the formula.
void CheckPiReuseAlongTrial(double psi, double upsilon, int past_action, int greedy_action,
                            uint64_t seed) {
  constexpr int kTrials = 20000, kSteps = 100;
  QTable past(3), q(3);
  past.at(0, past_action) = 1.0;
  q.at(0, greedy_action) = 0.5;
  StrategySpec spec = PaperStrategy(StrategyKind::kPiReuse);
  spec.psi = psi;
  spec.upsilon = upsilon;
  auto e = Make(spec, &past, 3);
  Rng rng = MakeRng(seed, 0);
  std::vector<std::vector<long>> counts(kSteps + 1, std::vector<long>(kNumActions, 0));
  for (int k = 0; k < kTrials; ++k) {
    e->BeginTrial(k);
    for (int h = 1; h <= kSteps; ++h) ++counts[h][e->Choose(q, 0, rng)];
  }
  for (const int h : {1, 2, 3, 5, 10, 14, 20, 30, 50, 100}) {
    ExpectDistribution(counts[h],
                       PiReuseActionProbabilities(psi, upsilon, h, past_action, greedy_action),
                       "psi " + std::to_string(psi) + " upsilon " + std::to_string(upsilon) +
                           " step " + std::to_string(h));
  }
}

TEST(PiReuseExplorerTest, DistributionAlongTrialPaperParameters) {
  CheckPiReuseAlongTrial(1.0, 0.95, kEast, kSouth, 50);
}

TEST(PiReuseExplorerTest, DistributionAlongTrialOtherParameters) {
  CheckPiReuseAlongTrial(0.8, 0.9, kWest, kNorth, 51);
  CheckPiReuseAlongTrial(0.5, 1.0, kNorth, kEast, 52);  // No decay.
}

TEST(PiReuseExplorerTest, DistributionWhenPastAndGreedyAgree) {
  CheckPiReuseAlongTrial(1.0, 0.95, kSouth, kSouth, 53);
}

TEST(PiReuseExplorerTest, FirstStepFollowsPastPolicyInEveryState) {
  // psi = 1: step 1 of every trial takes the past policy's action, state by
  // state, whatever the new policy says.
  QTable past(8), q(8);
  for (int s = 0; s < 8; ++s) {
    past.at(s, s % kNumActions) = 1.0;
    q.at(s, (s + 1) % kNumActions) = 1.0;
  }
  auto e = Make(PaperStrategy(StrategyKind::kPiReuse), &past, 8);
  Rng rng = MakeRng(54, 0);
  for (int k = 0; k < 200; ++k) {
    e->BeginTrial(k);
    const int s = k % 8;
    EXPECT_EQ(e->Choose(q, s, rng), s % kNumActions) << "trial " << k;
    for (int h = 2; h <= 50; ++h) e->Choose(q, s, rng);  // Decays psi.
  }
}

TEST(PiReuseExplorerTest, PastPolicyTiesAreBrokenUniformly) {
  QTable past(1), q(1);
  past.at(0, kNorth) = past.at(0, kWest) = 2.0;
  q.at(0, kEast) = 1.0;
  auto e = Make(PaperStrategy(StrategyKind::kPiReuse), &past, 1);
  Rng rng = MakeRng(55, 0);
  std::vector<long> counts(kNumActions, 0);
  for (int k = 0; k < kDraws; ++k) {
    e->BeginTrial(k);
    ++counts[e->Choose(q, 0, rng)];  // Step 1: psi_1 = 1.
  }
  ExpectDistribution(counts, {0.5, 0, 0, 0.5}, "past ties");
}

TEST(PiReuseExplorerTest, ZeroPsiIsEpsilonGreedyWithFullGreed) {
  // psi = 0: P(past) = 0 and epsilon = 1 - 0: always the new greedy action.
  QTable past(1), q(1);
  past.at(0, kNorth) = 1.0;
  q.at(0, kWest) = 1.0;
  StrategySpec spec = PaperStrategy(StrategyKind::kPiReuse);
  spec.psi = 0;
  auto e = Make(spec, &past, 1);
  ExpectDistribution(Sample(*e, q, 0, 56, 5000), {0, 0, 0, 1}, "psi 0");
}

}  // namespace
}  // namespace policy_reuse
