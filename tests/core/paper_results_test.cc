// The paper's qualitative results on the office map (sections 5.4 and 6.3),
// at a small scale: pi-reuse of a similar past policy (Pi4, Pi1) beats
// learning from scratch, pi-reuse of a dissimilar one (Pi2, Pi3) does not,
// and Policy Reuse (Table 2) selects a similar policy.
//
// Each test runs in its own process under ctest, so keep this suite to few
// tests: every one pays for learning the four past policies.
#include <array>
#include <string>
#include <vector>

#include "common/converged_policy.h"
#include "common/environment.h"
#include "common/evaluation.h"
#include "common/experiment.h"
#include "common/office.h"
#include "common/parallel.h"
#include "common/policy_reuse.h"
#include "common/q_table.h"
#include "gtest/gtest.h"

namespace policy_reuse {
namespace {

class PaperResultsTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    auto omega = Environment::Create(OfficeMap(), OfficeTaskOmega());
    ASSERT_TRUE(omega.ok());
    omega_ = new Environment(*std::move(omega));
    // Pi1..Pi4: (near-)optimal policies of the past tasks, learned once.
    ParallelFor(4, 2, [](int i) {
      auto env = Environment::Create(OfficeMap(), OfficePastTask(i + 1));
      past_[i] = new QTable(LearnConvergedPolicy(*env, 1000 + i));
    });
  }
  static void TearDownTestSuite() {
    delete omega_;
    for (QTable*& q : past_) delete q;
  }

  static Environment* omega_;
  static std::array<QTable*, 4> past_;
};

Environment* PaperResultsTest::omega_ = nullptr;
std::array<QTable*, 4> PaperResultsTest::past_ = {};

TEST_F(PaperResultsTest, PastPoliciesSolveTheirOwnTasks) {
  for (int i = 0; i < 4; ++i) {
    auto env = Environment::Create(OfficeMap(), OfficePastTask(i + 1));
    ASSERT_TRUE(env.ok());
    Rng rng = MakeRng(50, i);
    const GreedyTest t = TestGreedy(*env, *past_[i], {}, 500, rng);
    EXPECT_GT(t.success_rate, 0.99) << "Pi" << i + 1;
    // Every start is at most ~35 noisy steps from any goal on this map.
    EXPECT_LT(t.mean_steps, 25) << "Pi" << i + 1;
  }
}

TEST_F(PaperResultsTest, PiReuseOfSimilarPoliciesBeatsLearningFromScratch) {
  std::vector<MethodSpec> methods(5);
  methods[0].name = "scratch";
  methods[0].strategy = PaperStrategy(StrategyKind::kEpsilonGreedy);
  for (int i = 0; i < 4; ++i) {
    methods[i + 1].name = "Pi" + std::to_string(i + 1);
    methods[i + 1].strategy = PaperStrategy(StrategyKind::kPiReuse);
    methods[i + 1].past = past_[i];
  }
  ExperimentOptions options;
  options.runs = 5;
  options.trials = 400;
  options.seed = 2006;
  options.threads = 2;
  options.test_every = 0;
  auto results = RunExperiment(*omega_, methods, options);
  ASSERT_TRUE(results.ok()) << results.status();
  // W after 400 trials: the running average gain at trial 400, mean of runs.
  std::array<double, 5> w{};
  for (int m = 0; m < 5; ++m) {
    w[m] = (*results)[m].learning.mean[399];
    RecordProperty((*results)[m].name, std::to_string(w[m]));
  }
  const double scratch = w[0], pi1 = w[1], pi2 = w[2], pi3 = w[3], pi4 = w[4];
  SCOPED_TRACE("W400: scratch " + std::to_string(scratch) + " Pi1 " + std::to_string(pi1) +
               " Pi2 " + std::to_string(pi2) + " Pi3 " + std::to_string(pi3) + " Pi4 " +
               std::to_string(pi4));
  // Similar past policies help...
  EXPECT_GT(pi4, scratch);
  EXPECT_GT(pi1, scratch);
  // ...dissimilar ones do not.
  EXPECT_LE(pi2, scratch);
  EXPECT_LE(pi3, scratch);
  // The similarity ranking of section 6: Pi4 and Pi1 above Pi2 and Pi3, by a
  // wide margin (reference values: 0.21 and 0.16 against 0.03 and 0.02).
  EXPECT_GT(std::min(pi4, pi1), 2 * std::max(pi2, pi3));
  EXPECT_GT(pi4, 0.1);
  EXPECT_LT(scratch, 0.1);
}

TEST_F(PaperResultsTest, PolicyReuseSelectsASimilarPolicy) {
  MethodSpec table2;
  table2.name = "policy-reuse";
  table2.kind = MethodSpec::Kind::kPolicyReuse;
  table2.candidates = {past_[0], past_[1], past_[2], past_[3]};
  table2.reuse.selection_trials = 100;  // K_s: 25 trials per past policy.
  table2.reuse.reuse_trials = 300;      // K_r.
  MethodSpec scratch;
  scratch.name = "scratch";
  scratch.strategy = PaperStrategy(StrategyKind::kEpsilonGreedy);
  ExperimentOptions options;
  options.runs = 10;
  options.trials = 400;
  options.seed = 2006;
  options.threads = 2;
  options.test_every = 0;
  auto results = RunExperiment(*omega_, {table2, scratch}, options);
  ASSERT_TRUE(results.ok()) << results.status();
  const std::vector<int>& chosen = (*results)[0].chosen;
  ASSERT_EQ(chosen.size(), 10u);
  int similar = 0;
  std::string picks;
  for (const int c : chosen) {
    similar += c == 0 || c == 3;  // Pi1 or Pi4.
    picks += "Pi" + std::to_string(c + 1) + " ";
  }
  EXPECT_GE(similar, 9) << "chosen per run: " << picks;
  // Even with the selection cost, it beats learning from scratch over the
  // first K_s + K_r = 400 trials (paper, Figure 6).
  EXPECT_GT((*results)[0].learning.mean[399], (*results)[1].learning.mean[399]);
}

}  // namespace
}  // namespace policy_reuse
