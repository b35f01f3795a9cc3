// Experiments: bit-identical results for any thread count, seeding; and the
// statistics and parallel helpers they rest on.
#include "common/experiment.h"

#include <atomic>
#include <cmath>
#include <string>
#include <vector>

#include "common/converged_policy.h"
#include "common/environment.h"
#include "common/office.h"
#include "common/parallel.h"
#include "common/statistics.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"

namespace policy_reuse {
namespace {

using ::testing::HasSubstr;

// ------------------------------------------------------------ statistics

TEST(StatisticsTest, MeanAndSampleStddev) {
  const Band b = MeanAndStddev({{1, 2, 0}, {3, 6, 0}, {5, 10, 0}});
  EXPECT_EQ(b.mean, (std::vector<double>{3, 6, 0}));
  ASSERT_EQ(b.stddev.size(), 3u);
  EXPECT_DOUBLE_EQ(b.stddev[0], 2.0);  // Values 1, 3, 5: variance 8 / (3 - 1).
  EXPECT_DOUBLE_EQ(b.stddev[1], 4.0);
  EXPECT_EQ(b.stddev[2], 0.0);
  const Band two = MeanAndStddev({{0.0}, {1.0}});
  EXPECT_DOUBLE_EQ(two.mean[0], 0.5);
  EXPECT_DOUBLE_EQ(two.stddev[0], std::sqrt(0.5));
}

TEST(StatisticsTest, OneRunHasZeroSpreadAndNoRunsIsEmpty) {
  const Band one = MeanAndStddev({{0.25, 0.5}});
  EXPECT_EQ(one.mean, (std::vector<double>{0.25, 0.5}));
  EXPECT_EQ(one.stddev, (std::vector<double>{0, 0}));
  const Band none = MeanAndStddev({});
  EXPECT_TRUE(none.mean.empty());
  EXPECT_TRUE(none.stddev.empty());
  const Band empty_runs = MeanAndStddev({{}, {}});
  EXPECT_TRUE(empty_runs.mean.empty());
}

// -------------------------------------------------------------- parallel

TEST(ParallelForTest, CoversEveryIndexOnce) {
  for (const int threads : {0, 1, 2, 3, 8}) {
    for (const int n : {0, 1, 2, 5, 1000}) {
      std::vector<std::atomic<int>> hits(n);
      ParallelFor(n, threads, [&](int i) {
        ASSERT_GE(i, 0);
        ASSERT_LT(i, n);
        hits[i].fetch_add(1);
      });
      for (int i = 0; i < n; ++i) {
        EXPECT_EQ(hits[i].load(), 1) << "n " << n << " threads " << threads << " index " << i;
      }
    }
  }
  EXPECT_GE(DefaultThreadCount(), 1);
}

TEST(ParallelForTest, NegativeCountDoesNothing) {
  int calls = 0;
  ParallelFor(-3, 2, [&](int) { ++calls; });
  EXPECT_EQ(calls, 0);
}

// ----------------------------------------------------------- experiments

class ExperimentTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    auto env = Environment::Create(OfficeMap(), OfficeTaskOmega());
    ASSERT_TRUE(env.ok());
    env_ = new Environment(*std::move(env));
    // Cheap stand-ins for past policies: short convergence runs.
    const ConvergenceSchedule quick{{0.2}, 1500, 0.95, 100};
    for (int i = 1; i <= 4; ++i) {
      auto past_env = Environment::Create(OfficeMap(), OfficePastTask(i));
      ASSERT_TRUE(past_env.ok());
      past_[i - 1] = new QTable(LearnConvergedPolicy(*past_env, i, quick));
    }
  }
  static void TearDownTestSuite() {
    delete env_;
    for (QTable*& q : past_) delete q;
  }

  static std::vector<MethodSpec> Methods() {
    MethodSpec scratch;
    scratch.name = "scratch";
    scratch.strategy = PaperStrategy(StrategyKind::kEpsilonGreedy);
    MethodSpec reuse;
    reuse.name = "pi-reuse";
    reuse.strategy = PaperStrategy(StrategyKind::kPiReuse);
    reuse.past = past_[3];
    MethodSpec boltzmann;
    boltzmann.name = "boltzmann";
    boltzmann.strategy = PaperStrategy(StrategyKind::kBoltzmann);
    MethodSpec table2;
    table2.name = "policy-reuse";
    table2.kind = MethodSpec::Kind::kPolicyReuse;
    table2.candidates = {past_[0], past_[1], past_[2], past_[3]};
    table2.reuse.selection_trials = 20;
    table2.reuse.reuse_trials = 60;
    return {scratch, reuse, boltzmann, table2};
  }

  static ExperimentOptions Options(int threads, uint64_t seed = 5) {
    ExperimentOptions o;
    o.runs = 4;
    o.trials = 120;
    o.seed = seed;
    o.threads = threads;
    o.test_every = 40;
    o.test_trials = 30;
    return o;
  }

  static std::vector<MethodResult> Run(const ExperimentOptions& options) {
    auto r = RunExperiment(*env_, Methods(), options);
    EXPECT_TRUE(r.ok()) << r.status();
    return r.ok() ? *std::move(r) : std::vector<MethodResult>{};
  }

  static Environment* env_;
  static QTable* past_[4];
};

Environment* ExperimentTest::env_ = nullptr;
QTable* ExperimentTest::past_[4] = {};

// Exact equality of every number of two experiments.
void ExpectIdentical(const std::vector<MethodResult>& a, const std::vector<MethodResult>& b) {
  ASSERT_EQ(a.size(), b.size());
  for (size_t m = 0; m < a.size(); ++m) {
    SCOPED_TRACE(a[m].name);
    EXPECT_EQ(a[m].name, b[m].name);
    EXPECT_EQ(a[m].gains, b[m].gains);
    EXPECT_EQ(a[m].learning.mean, b[m].learning.mean);
    EXPECT_EQ(a[m].learning.stddev, b[m].learning.stddev);
    EXPECT_EQ(a[m].test_trials, b[m].test_trials);
    EXPECT_EQ(a[m].test_gain.mean, b[m].test_gain.mean);
    EXPECT_EQ(a[m].test_gain.stddev, b[m].test_gain.stddev);
    EXPECT_EQ(a[m].test_steps.mean, b[m].test_steps.mean);
    EXPECT_EQ(a[m].test_steps.stddev, b[m].test_steps.stddev);
    EXPECT_EQ(a[m].chosen, b[m].chosen);
  }
}

TEST_F(ExperimentTest, ResultsHaveExpectedShape) {
  const std::vector<MethodResult> r = Run(Options(1));
  ASSERT_EQ(r.size(), 4u);
  for (int m = 0; m < 3; ++m) {
    SCOPED_TRACE(r[m].name);
    ASSERT_EQ(r[m].gains.size(), 4u);
    for (const auto& run : r[m].gains) EXPECT_EQ(run.size(), 120u);
    EXPECT_EQ(r[m].learning.mean.size(), 120u);
    EXPECT_EQ(r[m].test_trials, (std::vector<int>{40, 80, 120}));
    EXPECT_EQ(r[m].test_gain.mean.size(), 3u);
    EXPECT_EQ(r[m].test_steps.mean.size(), 3u);
    EXPECT_TRUE(r[m].chosen.empty());
    // The learning curve is the mean over runs of the running averages.
    double sum = 0;
    for (const auto& run : r[m].gains) {
      double total = 0;
      for (double g : run) total += g;
      sum += total / 120;
    }
    EXPECT_DOUBLE_EQ(r[m].learning.mean.back(), sum / 4);
    for (double steps : r[m].test_steps.mean) {
      EXPECT_GE(steps, 1);
      EXPECT_LE(steps, 100);
    }
  }
  // Policy Reuse runs K_s + K_r trials, reports the choice, and has no test
  // curve.
  EXPECT_EQ(r[3].name, "policy-reuse");
  for (const auto& run : r[3].gains) EXPECT_EQ(run.size(), 80u);
  ASSERT_EQ(r[3].chosen.size(), 4u);
  for (int c : r[3].chosen) {
    EXPECT_GE(c, 0);
    EXPECT_LT(c, 4);
  }
}

TEST_F(ExperimentTest, BitIdenticalForAnyThreadCount) {
  const std::vector<MethodResult> one = Run(Options(1));
  ExpectIdentical(one, Run(Options(2)));
  ExpectIdentical(one, Run(Options(3)));
}

TEST_F(ExperimentTest, SameSeedSameCurvesDifferentSeedDifferent) {
  const std::vector<MethodResult> a = Run(Options(2, 77));
  ExpectIdentical(a, Run(Options(2, 77)));
  const std::vector<MethodResult> b = Run(Options(2, 78));
  ASSERT_EQ(a.size(), b.size());
  for (size_t m = 0; m < a.size(); ++m) {
    EXPECT_NE(a[m].gains, b[m].gains) << a[m].name;
    EXPECT_NE(a[m].learning.mean, b[m].learning.mean) << a[m].name;
  }
  // Within one experiment, runs differ from each other.
  EXPECT_NE(a[0].gains[0], a[0].gains[1]);
}

TEST_F(ExperimentTest, RunResultsDoNotDependOnRunCountOrOtherMethods) {
  // Run r draws from its own streams: the first runs of a longer experiment
  // equal a shorter one, and a method alone gives what it gave with others.
  ExperimentOptions more = Options(2);
  more.runs = 6;
  const std::vector<MethodResult> six = Run(more);
  const std::vector<MethodResult> four = Run(Options(2));
  for (size_t m = 0; m < four.size(); ++m) {
    for (int run = 0; run < 4; ++run) EXPECT_EQ(six[m].gains[run], four[m].gains[run]);
  }
  auto alone = RunExperiment(*env_, {Methods()[1]}, Options(1));
  ASSERT_TRUE(alone.ok());
  EXPECT_EQ((*alone)[0].gains, four[1].gains);
}

TEST_F(ExperimentTest, Validation) {
  ExperimentOptions o = Options(1);
  o.runs = 0;
  EXPECT_THAT(std::string(RunExperiment(*env_, Methods(), o).status().message()),
              HasSubstr("runs must be at least 1"));
  o = Options(1);
  o.trials = -1;
  EXPECT_FALSE(RunExperiment(*env_, Methods(), o).ok());
  o = Options(1);
  o.learning.gamma = 2;
  EXPECT_THAT(std::string(RunExperiment(*env_, Methods(), o).status().message()),
              HasSubstr("gamma"));
  MethodSpec orphan;
  orphan.name = "orphan";
  orphan.strategy = PaperStrategy(StrategyKind::kPiReuse);  // No past policy.
  auto r = RunExperiment(*env_, {orphan}, Options(1));
  ASSERT_FALSE(r.ok());
  EXPECT_THAT(std::string(r.status().message()), HasSubstr("method 'orphan'"));
  EXPECT_THAT(std::string(r.status().message()), HasSubstr("needs a past policy"));
  MethodSpec too_few = Methods()[3];
  too_few.name = "too-few";
  too_few.reuse.selection_trials = 2;
  r = RunExperiment(*env_, {too_few}, Options(1));
  ASSERT_FALSE(r.ok());
  EXPECT_THAT(std::string(r.status().message()), HasSubstr("method 'too-few'"));
  EXPECT_THAT(std::string(r.status().message()), HasSubstr("selection_trials"));
}

TEST(ConvergedPolicyTest, DeterministicInSeed) {
  auto env = Environment::Create(OfficeMap(), OfficePastTask(4));
  ASSERT_TRUE(env.ok());
  const ConvergenceSchedule quick{{0.2, 0.05}, 300, 0.95, 100};
  const QTable a = LearnConvergedPolicy(*env, 3, quick);
  EXPECT_EQ(a, LearnConvergedPolicy(*env, 3, quick));
  EXPECT_NE(a, LearnConvergedPolicy(*env, 4, quick));
}

}  // namespace
}  // namespace policy_reuse
