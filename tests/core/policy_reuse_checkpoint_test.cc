// Checkpoints of a Policy Reuse run: resuming from any of them goes on
// exactly as the uninterrupted run did, bit for bit, in every phase.
#include <string>
#include <vector>

#include "common/converged_policy.h"
#include "common/environment.h"
#include "common/office.h"
#include "common/policy_reuse.h"
#include "common/random.h"
#include "gtest/gtest.h"

namespace policy_reuse {
namespace {

struct Seen {
  std::vector<double> gains;  // By trial index.
  std::vector<int> trial_index;
  std::vector<double> scores;
  int selected = -1;
};

// Records everything and takes a checkpoint every `every` trials.
class CheckpointingObserver final : public PolicyReuseObserver {
 public:
  explicit CheckpointingObserver(int every) : every_(every) {}
  bool OnTrial(ReusePhase, int, int trial, int, const TrialOutcome& o) override {
    seen.gains.push_back(o.gain);
    seen.trial_index.push_back(trial);
    return true;
  }
  void OnCandidateScored(int, double w) override { seen.scores.push_back(w); }
  void OnSelected(int chosen) override { seen.selected = chosen; }
  bool WantsCheckpoint(int trials_done) override { return every_ > 0 && trials_done % every_ == 0; }
  void OnCheckpoint(const PolicyReuseCheckpoint& c) override { checkpoints.push_back(c); }

  Seen seen;
  std::vector<PolicyReuseCheckpoint> checkpoints;

 private:
  int every_;
};

class CheckpointTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    auto env = Environment::Create(OfficeMap(), OfficeTaskOmega());
    ASSERT_TRUE(env.ok());
    env_ = new Environment(*std::move(env));
    good_ = new QTable(LearnConvergedPolicy(*env_, 1, {{0.2, 0.05}, 2000, 0.95, 100}));
    Rng rng = MakeRng(2, 0);
    noise_ = new QTable(env_->num_states());
    for (double& v : noise_->mutable_values()) v = UniformIn(rng, 0, 1);
  }
  static void TearDownTestSuite() {
    delete env_;
    delete good_;
    delete noise_;
  }
  static Environment* env_;
  static QTable* good_;
  static QTable* noise_;
};
Environment* CheckpointTest::env_ = nullptr;
QTable* CheckpointTest::good_ = nullptr;
QTable* CheckpointTest::noise_ = nullptr;

void ExpectResumesExactly(Environment& env, const std::vector<const QTable*>& candidates,
                          const PolicyReuseConfig& config, uint64_t seed, int every) {
  CheckpointingObserver full(every);
  Rng rng = MakeRng(seed, 0);
  auto whole = RunPolicyReuse(env, candidates, config, rng, &full);
  ASSERT_TRUE(whole.ok()) << whole.status();
  ASSERT_FALSE(full.checkpoints.empty());
  for (const PolicyReuseCheckpoint& c : full.checkpoints) {
    SCOPED_TRACE(testing::Message() << "resumed at trial " << c.trials_done);
    CheckpointingObserver rest(0);
    Rng other = MakeRng(seed + 1000, 0);  // Overwritten by the checkpoint.
    auto resumed = RunPolicyReuse(env, candidates, config, other, &rest, &c);
    ASSERT_TRUE(resumed.ok()) << resumed.status();
    // The trials after the checkpoint, the same ones with the same gains.
    const std::vector<double> tail(full.seen.gains.begin() + c.trials_done, full.seen.gains.end());
    EXPECT_EQ(rest.seen.gains, tail);
    ASSERT_FALSE(rest.seen.trial_index.empty());
    EXPECT_EQ(rest.seen.trial_index.front(), c.trials_done);
    // The scores it had not given yet, the same choice, the same table.
    const std::vector<double> later_scores(full.seen.scores.begin() + c.similarity.size(),
                                           full.seen.scores.end());
    EXPECT_EQ(rest.seen.scores, later_scores);
    EXPECT_EQ(resumed->similarity, whole->similarity);
    EXPECT_EQ(resumed->chosen, whole->chosen);
    EXPECT_EQ(resumed->learned, whole->learned);
  }
}

TEST_F(CheckpointTest, ResumingFromAnyCheckpointIsBitIdentical) {
  PolicyReuseConfig config;
  config.selection_trials = 41;  // 20 each and one left over for reuse.
  config.reuse_trials = 60;
  // Every 7 trials lands in both candidates' selection and in reuse.
  ExpectResumesExactly(*env_, {noise_, good_}, config, 5, 7);
}

TEST_F(CheckpointTest, ResumingFromScratchIsBitIdentical) {
  PolicyReuseConfig config;
  config.selection_trials = 0;
  config.reuse_trials = 90;
  ExpectResumesExactly(*env_, {}, config, 6, 13);
}

TEST_F(CheckpointTest, NoCheckpointAtTheEndOfASegment) {
  PolicyReuseConfig config;
  config.selection_trials = 20;
  config.reuse_trials = 10;
  CheckpointingObserver every(1);
  Rng rng = MakeRng(3, 0);
  ASSERT_TRUE(RunPolicyReuse(*env_, {noise_, good_}, config, rng, &every).ok());
  std::vector<int> at;
  for (const auto& c : every.checkpoints) at.push_back(c.trials_done);
  // Inside candidate 0 (1..9), candidate 1 (11..19) and reuse (21..29).
  std::vector<int> expected;
  for (int t = 1; t < 30; ++t) {
    if (t % 10 != 0) expected.push_back(t);
  }
  EXPECT_EQ(at, expected);
}

TEST_F(CheckpointTest, RejectsACheckpointOfAnotherRun) {
  PolicyReuseConfig config;
  config.selection_trials = 20;
  config.reuse_trials = 10;
  CheckpointingObserver every(5);
  Rng rng = MakeRng(3, 0);
  ASSERT_TRUE(RunPolicyReuse(*env_, {noise_, good_}, config, rng, &every).ok());
  PolicyReuseCheckpoint wrong = every.checkpoints.front();
  wrong.trials_done = 10;  // A segment boundary: never a checkpoint.
  auto r = RunPolicyReuse(*env_, {noise_, good_}, config, rng, nullptr, &wrong);
  EXPECT_EQ(r.status().code(), absl::StatusCode::kInvalidArgument);
  PolicyReuseCheckpoint garbled = every.checkpoints.front();
  garbled.rng_state = "not a state";
  r = RunPolicyReuse(*env_, {noise_, good_}, config, rng, nullptr, &garbled);
  EXPECT_EQ(r.status().code(), absl::StatusCode::kInvalidArgument);
}

TEST(RngStateTest, RestoredGeneratorContinuesTheSequence) {
  Rng a = MakeRng(9, 1);
  for (int i = 0; i < 1000; ++i) a();
  const std::string state = SaveRngState(a);
  Rng b = MakeRng(1, 1);
  ASSERT_TRUE(LoadRngState(state, b).ok());
  for (int i = 0; i < 1000; ++i) ASSERT_EQ(a(), b());
  EXPECT_FALSE(LoadRngState(state.substr(0, state.size() / 2), b).ok());
  EXPECT_FALSE(LoadRngState(state + " 7", b).ok());
}

}  // namespace
}  // namespace policy_reuse
