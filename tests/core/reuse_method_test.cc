// The reuse methods (reuse_method.h): table2 is RunPolicyReuse bit for bit,
// what each method streams and reports, successive halving's schedule,
// cancellation, errors, PRQ's and the bandit's choices on the office domain
// (section 6.3's question: which past policy is like Omega), and the same
// results for any thread count.
#include "common/reuse_method.h"

#include <cmath>
#include <string>
#include <vector>

#include "common/bandit.h"
#include "common/experiment.h"
#include "common/office.h"
#include "common/policy_reuse.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/core/office_library.h"

namespace policy_reuse {
namespace {

using ::testing::HasSubstr;
using testing::OfficeCandidates;
using testing::OmegaEnvironment;

MethodConfig Config(MethodKind kind, int ks = 100, int kr = 1900) {
  MethodConfig c;
  c.kind = kind;
  c.selection_trials = ks;
  c.reuse_trials = kr;
  return c;
}

absl::StatusOr<MethodRunResult> RunMethod(const MethodConfig& config,
                                          const std::vector<const QTable*>& candidates,
                                          uint64_t seed, MethodObserver* observer = nullptr) {
  auto method = MakeMethod(config);
  if (!method.ok()) return method.status();
  Environment env = OmegaEnvironment();
  Rng rng = MakeRng(seed, 0);
  return (*method)->Run(env, candidates, rng, observer);
}

// Keeps every streamed trial.
struct Streamed {
  int trial;
  MethodPhase phase;
  int policy;
  double gain;
  std::vector<double> w;
  std::vector<double> probabilities;
  double tau = 0;
  std::vector<int> live;
};

class StreamRecorder final : public MethodObserver {
 public:
  explicit StreamRecorder(int stop_after = -1) : stop_after_(stop_after) {}
  bool OnTrial(const MethodTrial& t) override {
    EXPECT_NE(t.learning, nullptr);
    trials.push_back({t.trial, t.phase, t.policy, t.outcome.gain,
                      std::vector<double>(t.w.begin(), t.w.end()),
                      std::vector<double>(t.probabilities.begin(), t.probabilities.end()), t.tau,
                      std::vector<int>(t.live.begin(), t.live.end())});
    return stop_after_ < 0 || static_cast<int>(trials.size()) < stop_after_;
  }
  void OnCandidateClosed(int candidate, int trials_so_far) override {
    closed.push_back({candidate, trials_so_far});
  }
  void OnSelected(int c) override { selected.push_back(c); }

  std::vector<Streamed> trials;
  std::vector<std::pair<int, int>> closed;
  std::vector<int> selected;

 private:
  int stop_after_;
};

TEST(ReuseMethodTest, NamesRoundTrip) {
  for (const MethodKind k :
       {MethodKind::kTable2, MethodKind::kPrq, MethodKind::kBandit, MethodKind::kScratch}) {
    auto parsed = ParseMethodKind(MethodKindName(k));
    ASSERT_TRUE(parsed.ok());
    EXPECT_EQ(*parsed, k);
  }
  EXPECT_THAT(std::string(ParseMethodKind("ucb").status().message()), HasSubstr("table2, prq"));
}

TEST(ReuseMethodTest, DefaultsAreThePapersAndTheIssues) {
  const MethodConfig c;
  EXPECT_EQ(c.kind, MethodKind::kTable2);
  EXPECT_EQ(c.selection_trials, 100);
  EXPECT_EQ(c.reuse_trials, 1900);
  EXPECT_EQ(c.psi, 1.0);
  EXPECT_EQ(c.upsilon, 0.95);
  EXPECT_EQ(c.prq.tau.start, 0.0);
  EXPECT_EQ(c.prq.tau.step, 0.05);
  EXPECT_EQ(c.prq.omega.kind, StrategyKind::kGreedy);
  EXPECT_EQ(c.scratch_strategy.kind, StrategyKind::kEpsilonGreedy);
}

TEST(ReuseMethodTest, RejectsBadConfigsNamingTheField) {
  MethodConfig c;
  c.psi = 1.5;
  EXPECT_THAT(std::string(MakeMethod(c).status().message()), HasSubstr("psi"));
  c = MethodConfig{};
  c.prq.tau.step = -1;
  EXPECT_THAT(std::string(MakeMethod(c).status().message()), HasSubstr("prq.tau"));
  c = MethodConfig{};
  c.prq.omega = PaperStrategy(StrategyKind::kBoltzmann);
  EXPECT_THAT(std::string(MakeMethod(c).status().message()), HasSubstr("prq.omega"));
  c = MethodConfig{};
  c.bandit.reuse.omega = PaperStrategy(StrategyKind::kEpsilonGreedy);
  c.bandit.reuse.omega.epsilon.max = 2;
  EXPECT_THAT(std::string(MakeMethod(c).status().message()), HasSubstr("bandit.reuse.omega"));
  c = MethodConfig{};
  c.reuse_trials = -1;
  EXPECT_FALSE(MakeMethod(c).ok());
}

TEST(ReuseMethodTest, RejectsCandidatesOfAnotherDomainAndTooSmallBudgets) {
  QTable small(10);
  for (const MethodKind k :
       {MethodKind::kTable2, MethodKind::kPrq, MethodKind::kBandit, MethodKind::kScratch}) {
    auto r = RunMethod(Config(k, 100, 10), {&small}, 1);
    ASSERT_FALSE(r.ok()) << MethodKindName(k);
    EXPECT_THAT(std::string(r.status().message()), HasSubstr("candidate 0 has 10 states"));
  }
  const std::vector<const QTable*> four = OfficeCandidates();
  auto bandit = RunMethod(Config(MethodKind::kBandit, 7, 10), four, 1);
  ASSERT_FALSE(bandit.ok());
  EXPECT_THAT(std::string(bandit.status().message()), HasSubstr("needs at least 8 for 4"));
  EXPECT_TRUE(RunMethod(Config(MethodKind::kBandit, 8, 10), four, 1).ok());
  EXPECT_FALSE(RunMethod(Config(MethodKind::kTable2, 3, 10), four, 1).ok());
}

TEST(ReuseMethodTest, Table2IsRunPolicyReuseBitForBit) {
  const std::vector<const QTable*> four = OfficeCandidates();
  for (const int ks : {100, 400, 0}) {
    const std::vector<const QTable*> candidates = ks == 0 ? std::vector<const QTable*>() : four;
    const MethodConfig config = Config(MethodKind::kTable2, ks == 0 ? 100 : ks, 300);
    StreamRecorder streamed;
    auto method = RunMethod(config, candidates, 11, &streamed);
    ASSERT_TRUE(method.ok()) << method.status();
    Environment env = OmegaEnvironment();
    Rng rng = MakeRng(11, 0);
    auto direct = RunPolicyReuse(env, candidates, Table2Config(config), rng);
    ASSERT_TRUE(direct.ok());
    ASSERT_EQ(method->trials.size(), direct->trials.size());
    for (size_t k = 0; k < direct->trials.size(); ++k) {
      EXPECT_EQ(method->trials[k].gain, direct->trials[k].gain) << k;
      EXPECT_EQ(method->trials[k].steps, direct->trials[k].steps) << k;
    }
    EXPECT_EQ(method->chosen, direct->chosen);
    EXPECT_EQ(method->learned, direct->learned);
    ASSERT_EQ(method->candidates.size(), direct->similarity.size());
    for (size_t i = 0; i < direct->similarity.size(); ++i) {
      EXPECT_DOUBLE_EQ(method->candidates[i].w, direct->similarity[i]);
      EXPECT_EQ(method->candidates[i].trials, direct->trials_per_candidate);
      EXPECT_LE(method->candidates[i].interval95.low, method->candidates[i].w);
      EXPECT_GE(method->candidates[i].interval95.high, method->candidates[i].w);
    }
    // Selection: the candidate being scored acts, with probability 1.
    const int per = direct->trials_per_candidate;
    for (const Streamed& t : streamed.trials) {
      const int expected = candidates.empty()  ? kNewPolicy
                           : t.trial < per * 4 ? t.trial / per
                                               : direct->chosen;
      EXPECT_EQ(t.policy, expected) << t.trial;
      const size_t slot = expected == kNewPolicy ? t.w.size() - 1 : expected;
      EXPECT_EQ(t.probabilities[slot], 1.0);
    }
    if (!candidates.empty()) {
      EXPECT_EQ(streamed.selected, std::vector<int>{direct->chosen});
      EXPECT_EQ(streamed.closed.size(), 4u);
    }
  }
}

TEST(ReuseMethodTest, ScratchIsEpsilonGreedyLearning) {
  StreamRecorder streamed;
  auto r = RunMethod(Config(MethodKind::kScratch, 100, 400), OfficeCandidates(), 5, &streamed);
  ASSERT_TRUE(r.ok());
  ExperimentOptions options;
  options.runs = 1;
  options.trials = 500;
  options.seed = 5;
  options.test_every = 0;
  MethodSpec spec;
  spec.name = "e";
  spec.strategy = PaperStrategy(StrategyKind::kEpsilonGreedy);
  auto direct = RunExperiment(OmegaEnvironment(), {spec}, options);
  ASSERT_TRUE(direct.ok());
  ASSERT_EQ(r->trials.size(), 500u);
  for (size_t k = 0; k < 500; ++k) EXPECT_EQ(r->trials[k].gain, (*direct)[0].gains[0][k]);
  EXPECT_EQ(r->chosen, -1);
  EXPECT_EQ(r->new_policy.trials, 500);
  for (const Streamed& t : streamed.trials) EXPECT_EQ(t.policy, kNewPolicy);
}

TEST(ReuseMethodTest, BanditHalvesOnScheduleAndReusesTheSurvivor) {
  StreamRecorder streamed;
  auto r = RunMethod(Config(MethodKind::kBandit, 100, 300), OfficeCandidates(), 3, &streamed);
  ASSERT_TRUE(r.ok()) << r.status();
  ASSERT_EQ(r->trials.size(), 400u);
  // n = 4, R = 2: round 1 gives 50 / 4 = 12 pulls each (48 trials), round 2
  // (100 - 48) / 2 = 26 each to the two best; the 0 left over go to reuse.
  std::vector<int> pulls(4, 0);
  int dropped = 0;
  for (const PolicyReport& c : r->candidates) {
    pulls[c.policy] = c.trials;
    if (c.dropped_after_round == 1) {
      ++dropped;
      EXPECT_EQ(c.trials, 12);
    } else if (c.dropped_after_round == 2) {
      EXPECT_EQ(c.trials, 38);
    } else {
      EXPECT_EQ(c.policy, r->chosen);
      EXPECT_EQ(c.trials, 38);
    }
  }
  EXPECT_EQ(dropped, 2);
  // Turns: trials 0..3 are arms 0..3.
  for (int k = 0; k < 4; ++k) EXPECT_EQ(streamed.trials[k].policy, k);
  for (int k = 0; k < 100; ++k) {
    EXPECT_EQ(streamed.trials[k].phase, MethodPhase::kSelection);
    EXPECT_EQ(streamed.trials[k].probabilities[streamed.trials[k].policy], 1.0);
    // Not drawn; the live arms are every one in round 1, then the two kept.
    EXPECT_TRUE(std::isnan(streamed.trials[k].tau));
    EXPECT_EQ(streamed.trials[k].live.size(), k < 48 ? 4u : 2u) << k;
  }
  for (const int arm : streamed.trials[99].live) {
    EXPECT_NE(pulls[arm], 12);  // Not one dropped after round 1.
  }
  EXPECT_EQ(streamed.closed.size(), 3u);
  EXPECT_EQ(streamed.closed[0].second, 48);
  EXPECT_EQ(streamed.closed[2].second, 100);
  EXPECT_EQ(streamed.selected, std::vector<int>{r->chosen});
  // Reuse: PRQ over the chosen policy and Pi_Omega only.
  for (int k = 100; k < 400; ++k) {
    const Streamed& t = streamed.trials[k];
    EXPECT_EQ(t.phase, MethodPhase::kReuse);
    EXPECT_TRUE(t.policy == r->chosen || t.policy == kNewPolicy) << t.policy;
    double sum = 0;
    for (size_t j = 0; j < t.probabilities.size(); ++j) {
      if (static_cast<int>(j) != r->chosen && j != 4) {
        EXPECT_EQ(t.probabilities[j], 0.0);
      }
      sum += t.probabilities[j];
    }
    EXPECT_NEAR(sum, 1.0, 1e-12);
    EXPECT_EQ(t.live, (std::vector<int>{r->chosen, 4}));
    EXPECT_EQ(t.tau, 0.05 * (k - 100));
  }
  // The first reuse episode: tau restarts at 0, so 1/2 each.
  EXPECT_DOUBLE_EQ(streamed.trials[100].probabilities[4], 0.5);
  EXPECT_GT(r->new_policy.trials, 0);
}

TEST(ReuseMethodTest, CancellingStopsEveryMethod) {
  for (const MethodKind k :
       {MethodKind::kTable2, MethodKind::kPrq, MethodKind::kBandit, MethodKind::kScratch}) {
    for (const int stop : {5, 150}) {
      StreamRecorder streamed(stop);
      auto r = RunMethod(Config(k, 100, 300), OfficeCandidates(), 2, &streamed);
      ASSERT_TRUE(r.ok()) << MethodKindName(k);
      EXPECT_TRUE(r->cancelled) << MethodKindName(k);
      EXPECT_EQ(static_cast<int>(r->trials.size()), stop) << MethodKindName(k);
    }
  }
}

// Section 6.3's question for the office domain: Pi4 (same room as Omega)
// and Pi1 (most routes to it pass Omega's room) are the similar policies.
bool Similar(int chosen) { return chosen == 3 || chosen == 0; }

TEST(ReuseMethodTest, PrqEndsWithTheHighestWOnPi4OrPi1InMostSeeds) {
  const std::vector<const QTable*> four = OfficeCandidates();
  int similar = 0;
  int pi4 = 0;
  constexpr int kSeeds = 10;
  for (int seed = 1; seed <= kSeeds; ++seed) {
    auto r = RunMethod(Config(MethodKind::kPrq), four, seed);
    ASSERT_TRUE(r.ok());
    similar += Similar(r->chosen) ? 1 : 0;
    pi4 += r->chosen == 3 ? 1 : 0;
    // The dissimilar policies are used ever less: few of the 2000
    // episodes go to Pi2 and Pi3.
    EXPECT_LT(r->candidates[1].trials + r->candidates[2].trials, 400) << "seed " << seed;
  }
  EXPECT_GE(similar, 9);
  EXPECT_GE(pi4, 7);
}

TEST(ReuseMethodTest, BanditFindsASimilarPolicyWithAQuarterOfTable2sBudget) {
  const std::vector<const QTable*> four = OfficeCandidates();
  constexpr int kSeeds = 20;
  int bandit_similar = 0;
  int table2_400_similar = 0;
  int table2_100_pi4 = 0;
  int bandit_pi4 = 0;
  for (int seed = 1; seed <= kSeeds; ++seed) {
    auto bandit = RunMethod(Config(MethodKind::kBandit, 100, 0), four, seed);
    auto table2 = RunMethod(Config(MethodKind::kTable2, 400, 0), four, seed);
    auto table2_100 = RunMethod(Config(MethodKind::kTable2, 100, 0), four, seed);
    ASSERT_TRUE(bandit.ok() && table2.ok() && table2_100.ok());
    bandit_similar += Similar(bandit->chosen) ? 1 : 0;
    bandit_pi4 += bandit->chosen == 3 ? 1 : 0;
    table2_400_similar += Similar(table2->chosen) ? 1 : 0;
    table2_100_pi4 += table2_100->chosen == 3 ? 1 : 0;
    // The two dissimilar policies cost 12 trials each, not table2's 100.
    EXPECT_LE(bandit->candidates[1].trials + bandit->candidates[2].trials, 50) << seed;
  }
  EXPECT_GE(bandit_similar, 18);  // With 100 trials: most seeds.
  EXPECT_GE(table2_400_similar, 18);
  EXPECT_GE(bandit_pi4, table2_100_pi4) << "table2 on the same 100 trials";
}

TEST(ReuseMethodTest, SameSeedSameResultOnAnyNumberOfThreads) {
  std::vector<MethodSpec> methods;
  for (const MethodKind k :
       {MethodKind::kTable2, MethodKind::kPrq, MethodKind::kBandit, MethodKind::kScratch}) {
    MethodSpec m;
    m.name = std::string(MethodKindName(k));
    m.kind = MethodSpec::Kind::kMethod;
    m.method = Config(k, 100, 200);
    m.candidates = OfficeCandidates();
    methods.push_back(m);
  }
  ExperimentOptions options;
  options.runs = 4;
  options.trials = 300;
  options.seed = 77;
  options.test_every = 100;
  options.test_trials = 50;
  std::vector<std::vector<MethodResult>> by_threads;
  for (const int threads : {1, 2, 3}) {
    options.threads = threads;
    auto r = RunExperiment(OmegaEnvironment(), methods, options);
    ASSERT_TRUE(r.ok()) << r.status();
    by_threads.push_back(*std::move(r));
  }
  for (size_t t = 1; t < by_threads.size(); ++t) {
    for (size_t m = 0; m < methods.size(); ++m) {
      EXPECT_EQ(by_threads[t][m].gains, by_threads[0][m].gains) << methods[m].name;
      EXPECT_EQ(by_threads[t][m].test_gain.mean, by_threads[0][m].test_gain.mean);
      EXPECT_EQ(by_threads[t][m].chosen, by_threads[0][m].chosen);
      EXPECT_EQ(by_threads[t][m].candidate_w, by_threads[0][m].candidate_w);
    }
  }
  // And a different seed gives a different run.
  options.seed = 78;
  auto other = RunExperiment(OmegaEnvironment(), methods, options);
  ASSERT_TRUE(other.ok());
  EXPECT_NE((*other)[1].gains, by_threads[0][1].gains);
}

}  // namespace
}  // namespace policy_reuse
