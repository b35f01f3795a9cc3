// pi-reuse (Table 1) and the Policy Reuse algorithm (Table 2): trial
// accounting, the observer protocol, cancellation, validation.
#include "common/policy_reuse.h"

#include <string>
#include <vector>

#include "common/converged_policy.h"
#include "common/environment.h"
#include "common/office.h"
#include "common/q_table.h"
#include "common/random.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"

namespace policy_reuse {
namespace {

using ::testing::HasSubstr;

struct Event {
  enum Type { kTrial, kScored, kSelected } type;
  ReusePhase phase = ReusePhase::kScratch;
  int candidate = 0;  // Also the chosen one for kSelected.
  int trial = 0;
  int phase_trial = 0;
  double value = 0;  // Gain, or similarity for kScored.
};

class RecordingObserver final : public PolicyReuseObserver {
 public:
  explicit RecordingObserver(int cancel_at = -1) : cancel_at_(cancel_at) {}
  bool OnTrial(ReusePhase phase, int candidate, int trial, int phase_trial,
               const TrialOutcome& outcome) override {
    events.push_back({Event::kTrial, phase, candidate, trial, phase_trial, outcome.gain});
    outcomes.push_back(outcome);
    return trial != cancel_at_;
  }
  void OnCandidateScored(int candidate, double similarity) override {
    events.push_back({Event::kScored, ReusePhase::kSelection, candidate, 0, 0, similarity});
  }
  void OnSelected(int chosen) override {
    events.push_back({Event::kSelected, ReusePhase::kSelection, chosen, 0, 0, 0});
  }
  int Count(Event::Type type) const {
    int n = 0;
    for (const Event& e : events) n += e.type == type;
    return n;
  }
  std::vector<Event> events;
  std::vector<TrialOutcome> outcomes;

 private:
  int cancel_at_;
};

class PolicyReuseTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    auto env = Environment::Create(OfficeMap(), OfficeTaskOmega());
    ASSERT_TRUE(env.ok());
    env_ = new Environment(*std::move(env));
    // A rough policy for Omega itself (a short convergence run) and two
    // arbitrary tables.
    good_ = new QTable(LearnConvergedPolicy(*env_, 1, {{0.2, 0.05}, 2000, 0.95, 100}));
    Rng rng = MakeRng(2, 0);
    noise_a_ = new QTable(env_->num_states());
    noise_b_ = new QTable(env_->num_states());
    for (double& v : noise_a_->mutable_values()) v = UniformIn(rng, 0, 1);
    for (double& v : noise_b_->mutable_values()) v = UniformIn(rng, 0, 1);
  }
  static void TearDownTestSuite() {
    delete env_;
    delete good_;
    delete noise_a_;
    delete noise_b_;
  }

  static PolicyReuseConfig Config(int ks, int kr) {
    PolicyReuseConfig c;
    c.selection_trials = ks;
    c.reuse_trials = kr;
    return c;
  }

  static Environment* env_;
  static QTable* good_;
  static QTable* noise_a_;
  static QTable* noise_b_;
};

Environment* PolicyReuseTest::env_ = nullptr;
QTable* PolicyReuseTest::good_ = nullptr;
QTable* PolicyReuseTest::noise_a_ = nullptr;
QTable* PolicyReuseTest::noise_b_ = nullptr;

void ExpectInvalid(const absl::StatusOr<PolicyReuseResult>& r, absl::string_view part) {
  ASSERT_FALSE(r.ok()) << part;
  EXPECT_EQ(r.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(std::string(r.status().message()), HasSubstr(std::string(part)));
}

TEST_F(PolicyReuseTest, RejectsFewerSelectionTrialsThanCandidates) {
  Rng rng = MakeRng(1, 0);
  const std::vector<const QTable*> four = {good_, noise_a_, noise_b_, good_};
  ExpectInvalid(RunPolicyReuse(*env_, four, Config(3, 10), rng),
                "selection_trials (K_s) is 3 but there are 4 candidates");
  ExpectInvalid(RunPolicyReuse(*env_, four, Config(0, 10), rng), "selection_trials");
  EXPECT_TRUE(RunPolicyReuse(*env_, four, Config(4, 0), rng).ok());
}

TEST_F(PolicyReuseTest, RejectsBadConfigAndCandidates) {
  Rng rng = MakeRng(1, 0);
  const std::vector<const QTable*> one = {good_};
  PolicyReuseConfig c = Config(10, 10);
  c.psi = 1.5;
  ExpectInvalid(RunPolicyReuse(*env_, one, c, rng), "psi is 1.5");
  c = Config(10, 10);
  c.upsilon = -0.5;
  ExpectInvalid(RunPolicyReuse(*env_, one, c, rng), "upsilon");
  ExpectInvalid(RunPolicyReuse(*env_, one, Config(-1, 10), rng), "must not be negative");
  ExpectInvalid(RunPolicyReuse(*env_, one, Config(10, -1), rng), "must not be negative");
  ExpectInvalid(RunPolicyReuse(*env_, one, Config(kMaxTrials, 1), rng), "at most");
  c = Config(10, 10);
  c.learning.alpha = 0;
  ExpectInvalid(RunPolicyReuse(*env_, one, c, rng), "alpha");
  const QTable small(10);
  ExpectInvalid(RunPolicyReuse(*env_, {good_, &small}, Config(10, 10), rng),
                "candidate 1 has 10 states but the domain has 504");
  ExpectInvalid(RunPolicyReuse(*env_, {nullptr}, Config(10, 10), rng), "candidate 0");
  EXPECT_EQ(ValidatePolicyReuse(Config(10, 10), 1, 0).code(), absl::StatusCode::kInvalidArgument);
  EXPECT_TRUE(ValidatePolicyReuse(Config(10, 10), 10, 504).ok());
  EXPECT_FALSE(ValidatePolicyReuse(Config(10, 10), 11, 504).ok());
  c = Config(10, 10);
  c.scratch_strategy = PaperStrategy(StrategyKind::kPiReuse);  // No past policy to reuse.
  EXPECT_FALSE(RunPolicyReuse(*env_, {}, c, rng).ok());
}

TEST_F(PolicyReuseTest, NoCandidatesLearnsFromScratchForAllTrials) {
  Rng rng = MakeRng(3, 0);
  RecordingObserver observer;
  auto r = RunPolicyReuse(*env_, {}, Config(7, 5), rng, &observer);
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_EQ(r->chosen, -1);
  EXPECT_EQ(r->trials_per_candidate, 0);
  EXPECT_TRUE(r->similarity.empty());
  EXPECT_FALSE(r->cancelled);
  EXPECT_EQ(r->trials.size(), 12u);
  EXPECT_EQ(r->learned.num_states(), 504);
  ASSERT_EQ(observer.events.size(), 12u);
  for (int k = 0; k < 12; ++k) {
    const Event& e = observer.events[k];
    EXPECT_EQ(e.type, Event::kTrial);
    EXPECT_EQ(e.phase, ReusePhase::kScratch);
    EXPECT_EQ(e.candidate, -1);
    EXPECT_EQ(e.trial, k);
    EXPECT_EQ(e.phase_trial, k);
    EXPECT_EQ(e.value, r->trials[k].gain);
  }
}

TEST_F(PolicyReuseTest, ObserverSeesEveryTrialInOrder) {
  // K_s = 10 over n = 4 candidates: 2 trials each; the 2 left over go to
  // the reuse phase, 5 + 2 trials.
  Rng rng = MakeRng(4, 0);
  RecordingObserver observer;
  const std::vector<const QTable*> four = {noise_a_, good_, noise_b_, noise_a_};
  auto r = RunPolicyReuse(*env_, four, Config(10, 5), rng, &observer);
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_FALSE(r->cancelled);
  EXPECT_EQ(r->trials_per_candidate, 2);
  EXPECT_EQ(r->trials.size(), 15u);
  ASSERT_EQ(r->similarity.size(), 4u);
  // The expected event sequence.
  std::vector<Event> expected;
  int trial = 0;
  for (int i = 0; i < 4; ++i) {
    for (int k = 0; k < 2; ++k) {
      expected.push_back({Event::kTrial, ReusePhase::kSelection, i, trial++, k, 0});
    }
    expected.push_back({Event::kScored, ReusePhase::kSelection, i, 0, 0, r->similarity[i]});
  }
  expected.push_back({Event::kSelected, ReusePhase::kSelection, r->chosen, 0, 0, 0});
  for (int k = 0; k < 7; ++k) {
    expected.push_back({Event::kTrial, ReusePhase::kReuse, r->chosen, trial++, k, 0});
  }
  ASSERT_EQ(observer.events.size(), expected.size());
  for (size_t j = 0; j < expected.size(); ++j) {
    const Event& got = observer.events[j];
    const Event& want = expected[j];
    EXPECT_EQ(got.type, want.type) << "event " << j;
    EXPECT_EQ(got.phase, want.phase) << "event " << j;
    EXPECT_EQ(got.candidate, want.candidate) << "event " << j;
    EXPECT_EQ(got.trial, want.trial) << "event " << j;
    EXPECT_EQ(got.phase_trial, want.phase_trial) << "event " << j;
    if (want.type == Event::kScored) {
      EXPECT_EQ(got.value, want.value) << "event " << j;
    }
  }
  // The observer's outcomes are the result's trials; each similarity is the
  // mean gain of its candidate's trials.
  ASSERT_EQ(observer.outcomes.size(), r->trials.size());
  for (size_t k = 0; k < r->trials.size(); ++k) {
    EXPECT_EQ(observer.outcomes[k].gain, r->trials[k].gain);
    EXPECT_EQ(observer.outcomes[k].steps, r->trials[k].steps);
  }
  for (int i = 0; i < 4; ++i) {
    EXPECT_DOUBLE_EQ(r->similarity[i], (r->trials[2 * i].gain + r->trials[2 * i + 1].gain) / 2);
  }
}

TEST_F(PolicyReuseTest, ChoosesHighestSimilarityFirstOnTies) {
  Rng rng = MakeRng(5, 0);
  auto r = RunPolicyReuse(*env_, {noise_a_, good_, noise_b_}, Config(60, 10), rng);
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_EQ(r->trials_per_candidate, 20);
  int argmax = 0;
  for (int i = 1; i < 3; ++i) {
    if (r->similarity[i] > r->similarity[argmax]) argmax = i;
  }
  EXPECT_EQ(r->chosen, argmax);
  // A policy for the task itself beats arbitrary tables.
  EXPECT_EQ(r->chosen, 1);
  EXPECT_GT(r->similarity[1], 0.2);
  // Identical candidates tie: the first wins.
  Rng rng2 = MakeRng(6, 0);
  auto ties = RunPolicyReuse(*env_, {good_, good_}, Config(2, 0), rng2);
  ASSERT_TRUE(ties.ok());
  if (ties->similarity[0] >= ties->similarity[1]) {
    EXPECT_EQ(ties->chosen, 0);
  }
  Rng rng3 = MakeRng(7, 0);
  const QTable zero(env_->num_states());
  auto zeros = RunPolicyReuse(*env_, {&zero, &zero, &zero}, Config(3, 0), rng3);
  ASSERT_TRUE(zeros.ok());
  if (zeros->similarity == std::vector<double>{0, 0, 0}) {
    EXPECT_EQ(zeros->chosen, 0);
  }
}

TEST_F(PolicyReuseTest, CancellingDuringSelectionStopsEarly) {
  Rng rng = MakeRng(8, 0);
  // K_s = 9 over 3 candidates: trials 0-2 score candidate 0, 3-5 candidate 1.
  RecordingObserver observer(/*cancel_at=*/4);
  auto r = RunPolicyReuse(*env_, {noise_a_, good_, noise_b_}, Config(9, 20), rng, &observer);
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_TRUE(r->cancelled);
  EXPECT_EQ(r->trials.size(), 5u);
  EXPECT_EQ(observer.Count(Event::kTrial), 5);
  EXPECT_EQ(observer.Count(Event::kScored), 1);  // Candidate 0; 1 was cut short.
  EXPECT_EQ(observer.Count(Event::kSelected), 0);
  EXPECT_EQ(observer.events.back().trial, 4);
  EXPECT_EQ(observer.events.back().candidate, 1);
}

TEST_F(PolicyReuseTest, CancellingDuringReuseStopsEarly) {
  Rng rng = MakeRng(9, 0);
  RecordingObserver observer(/*cancel_at=*/10);
  auto r = RunPolicyReuse(*env_, {noise_a_, good_}, Config(4, 20), rng, &observer);
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_TRUE(r->cancelled);
  EXPECT_EQ(r->trials.size(), 11u);
  EXPECT_EQ(observer.Count(Event::kScored), 2);
  EXPECT_EQ(observer.Count(Event::kSelected), 1);
  EXPECT_EQ(observer.events.back().phase, ReusePhase::kReuse);
  EXPECT_EQ(observer.events.back().phase_trial, 6);
}

TEST_F(PolicyReuseTest, CancellingFromScratchStopsEarly) {
  Rng rng = MakeRng(10, 0);
  RecordingObserver observer(/*cancel_at=*/0);
  auto r = RunPolicyReuse(*env_, {}, Config(10, 10), rng, &observer);
  ASSERT_TRUE(r.ok());
  EXPECT_TRUE(r->cancelled);
  EXPECT_EQ(r->trials.size(), 1u);
}

TEST_F(PolicyReuseTest, SameSeedSameRun) {
  const auto run = [&](uint64_t seed) {
    Rng rng = MakeRng(seed, 0);
    auto r = RunPolicyReuse(*env_, {noise_a_, good_}, Config(20, 30), rng);
    EXPECT_TRUE(r.ok());
    return *std::move(r);
  };
  const PolicyReuseResult a = run(11), b = run(11), c = run(12);
  ASSERT_EQ(a.trials.size(), b.trials.size());
  std::vector<double> ga, gb, gc;
  for (size_t k = 0; k < a.trials.size(); ++k) {
    ga.push_back(a.trials[k].gain);
    gb.push_back(b.trials[k].gain);
    gc.push_back(c.trials[k].gain);
  }
  EXPECT_EQ(ga, gb);
  EXPECT_EQ(a.similarity, b.similarity);
  EXPECT_EQ(a.learned, b.learned);
  EXPECT_NE(ga, gc);
}

TEST_F(PolicyReuseTest, PiReuseRunsTrialsAndAveragesGain) {
  Rng rng = MakeRng(13, 0);
  std::vector<int> seen;
  auto r = PiReuse(*env_, *good_, PaperStrategy(StrategyKind::kEpsilonGreedy), {}, 30, rng,
                   [&](int k, const TrialOutcome&) {
                     seen.push_back(k);
                     return true;
                   });
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_TRUE(r->completed);
  ASSERT_EQ(r->trials.size(), 30u);
  EXPECT_EQ(seen.size(), 30u);
  double total = 0;
  for (const TrialOutcome& o : r->trials) total += o.gain;
  EXPECT_DOUBLE_EQ(r->average_gain, total / 30);
  EXPECT_GT(r->average_gain, 0.1);  // Reusing a policy for the same task.
  EXPECT_EQ(r->learned.num_states(), 504);
  // Stopping early.
  auto stopped = PiReuse(*env_, *good_, PaperStrategy(StrategyKind::kPiReuse), {}, 30, rng,
                         [](int k, const TrialOutcome&) { return k < 4; });
  ASSERT_TRUE(stopped.ok());
  EXPECT_FALSE(stopped->completed);
  EXPECT_EQ(stopped->trials.size(), 5u);
  // Bad parameters.
  StrategySpec bad = PaperStrategy(StrategyKind::kPiReuse);
  bad.psi = 2;
  EXPECT_FALSE(PiReuse(*env_, *good_, bad, {}, 3, rng).ok());
  const QTable small(3);
  EXPECT_FALSE(PiReuse(*env_, small, PaperStrategy(StrategyKind::kPiReuse), {}, 3, rng).ok());
}

}  // namespace
}  // namespace policy_reuse
