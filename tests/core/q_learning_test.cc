// Q-learning: the update rule, absorbing goals, the gain of equation 1, the
// horizon, and the trial loop.
#include "common/q_learning.h"

#include <cmath>
#include <string>
#include <vector>

#include "common/environment.h"
#include "common/evaluation.h"
#include "common/exploration.h"
#include "common/office.h"
#include "common/q_table.h"
#include "common/random.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/core/test_util.h"

namespace policy_reuse {
namespace {

using ::policy_reuse::testing::Corridor;
using ::testing::HasSubstr;

// Always takes the same action and records what it was asked.
class FixedExplorer final : public Explorer {
 public:
  explicit FixedExplorer(Action action) : action_(action) {}
  void BeginTrial(int trial) override { begun.push_back(trial); }
  Action Choose(const QTable&, int state, Rng&) override {
    states.push_back(state);
    return action_;
  }
  std::vector<int> begun;
  std::vector<int> states;

 private:
  Action action_;
};

// Uniformly random, counting its calls.
class CountingRandomExplorer final : public Explorer {
 public:
  void BeginTrial(int) override {}
  Action Choose(const QTable&, int, Rng& rng) override {
    ++calls;
    return static_cast<Action>(UniformIndex(rng, kNumActions));
  }
  int calls = 0;
};

Environment NoiselessEnv(const GridMap& map, const Task& task) {
  auto env = Environment::Create(map, task, Dynamics{1.0, 0.0});
  EXPECT_TRUE(env.ok()) << env.status();
  return *std::move(env);
}

QTable RandomTable(int num_states, Rng& rng) {
  QTable q(num_states);
  for (double& v : q.mutable_values()) v = UniformIn(rng, -1, 1);
  return q;
}

TEST(LearningParamsTest, Validation) {
  EXPECT_TRUE(ValidateLearningParams({}).ok());
  EXPECT_TRUE(ValidateLearningParams({1.0, 0.0, 1}).ok());
  EXPECT_TRUE(ValidateLearningParams({0.5, 1.0, kMaxHorizon}).ok());
  const auto expect_bad = [](LearningParams p, absl::string_view part) {
    const absl::Status s = ValidateLearningParams(p);
    EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument) << part;
    EXPECT_THAT(std::string(s.message()), HasSubstr(std::string(part)));
  };
  expect_bad({0.0, 0.95, 100}, "alpha");
  expect_bad({1.5, 0.95, 100}, "alpha");
  expect_bad({NAN, 0.95, 100}, "alpha");
  expect_bad({0.05, -0.1, 100}, "gamma");
  expect_bad({0.05, 1.01, 100}, "gamma");
  expect_bad({0.05, NAN, 100}, "gamma");
  expect_bad({0.05, 0.95, 0}, "horizon");
  expect_bad({0.05, 0.95, kMaxHorizon + 1}, "horizon");
}

TEST(QLearningTest, OneStepUpdateMatchesFormulaExactly) {
  // A noiseless corridor (1, 1)..(6, 1) with the goal at (6, 1); moving
  // East from any start cell other than (5, 1) enters a non-goal cell.
  const GridMap map = Corridor(6);
  Environment env = NoiselessEnv(map, Task{"t", {{6, 1}}});
  Rng table_rng = MakeRng(3, 0);
  const LearningParams params{0.3, 0.9, 1};
  int checked = 0;
  for (int i = 0; i < 50; ++i) {
    QTable q = RandomTable(env.num_states(), table_rng);
    const QTable before = q;
    FixedExplorer east(kEast);
    Rng rng = MakeRng(4, i);
    const TrialOutcome o = RunLearningTrial(env, q, east, params, rng);
    ASSERT_EQ(east.states.size(), 1u);
    const int s = east.states[0];
    const int next = env.state();
    ASSERT_EQ(next, s + 1);
    EXPECT_EQ(o.steps, 1);
    const double r = env.IsGoal(next) ? 1.0 : 0.0;
    const double successor = env.IsGoal(next) ? 0.0 : before.MaxValue(next);
    const double old = before.at(s, kEast);
    EXPECT_EQ(q.at(s, kEast), old + params.alpha * (r + params.gamma * successor - old));
    // Nothing else changed.
    for (int t = 0; t < env.num_states(); ++t) {
      for (int a = 0; a < kNumActions; ++a) {
        if (t != s || a != kEast) {
          EXPECT_EQ(q.at(t, a), before.at(t, a)) << t << " " << a;
        }
      }
    }
    checked += !env.IsGoal(next);
  }
  EXPECT_GT(checked, 20);  // Most starts are away from the goal.
}

TEST(QLearningTest, TerminalSuccessorValueIsZero) {
  // Corridor (1, 1)-(2, 1), goal (2, 1): every trial starts in (1, 1) and
  // the first move East enters the goal. The goal row holds large values
  // that must not be bootstrapped from.
  const GridMap map = Corridor(2);
  Environment env = NoiselessEnv(map, Task{"t", {{2, 1}}});
  const int start = map.Index(Cell{1, 1});
  const int goal = map.Index(Cell{2, 1});
  const LearningParams params{0.25, 0.95, 100};
  QTable q(env.num_states());
  for (int a = 0; a < kNumActions; ++a) q.at(goal, a) = 7.0;
  q.at(start, kEast) = 0.5;
  FixedExplorer east(kEast);
  Rng rng = MakeRng(5, 0);
  const TrialOutcome o = RunLearningTrial(env, q, east, params, rng);
  EXPECT_TRUE(o.reached_goal);
  EXPECT_EQ(o.steps, 1);
  EXPECT_EQ(o.gain, 1.0);
  EXPECT_EQ(q.at(start, kEast), 0.5 + 0.25 * (1.0 + 0.95 * 0.0 - 0.5));
  // Repeated trials converge to r = 1, not 1 + gamma * 7.
  for (int k = 0; k < 200; ++k) RunLearningTrial(env, q, east, params, rng);
  EXPECT_NEAR(q.at(start, kEast), 1.0, 1e-12);
  EXPECT_EQ(q.at(goal, kEast), 7.0);  // Never updated: the trial ends on entry.
}

TEST(QLearningTest, GainIsGammaToTheStepIndexOfTheGoal) {
  // Noiseless corridor (1, 1)..(8, 1), goal (8, 1), always East: from start
  // cell x the goal is entered at step index h = 7 - x (0-based).
  const GridMap map = Corridor(8);
  Environment env = NoiselessEnv(map, Task{"t", {{8, 1}}});
  const LearningParams params{0.05, 0.9, 100};
  Rng rng = MakeRng(6, 0);
  std::vector<bool> seen(8, false);
  for (int k = 0; k < 100; ++k) {
    QTable q(env.num_states());
    FixedExplorer east(kEast);
    const TrialOutcome o = RunLearningTrial(env, q, east, params, rng);
    const int x = map.CellAt(east.states[0]).x;
    const int h = 7 - x;
    seen[x] = true;
    EXPECT_TRUE(o.reached_goal);
    EXPECT_EQ(o.steps, h + 1);
    EXPECT_DOUBLE_EQ(o.gain, std::pow(0.9, h)) << "start x " << x;
  }
  for (int x = 1; x <= 7; ++x) EXPECT_TRUE(seen[x]) << x;
}

TEST(QLearningTest, FixedTrialHasSameGainAndLeavesTableAlone) {
  const GridMap map = Corridor(8);
  Environment env = NoiselessEnv(map, Task{"t", {{8, 1}}});
  Rng table_rng = MakeRng(7, 0);
  const QTable q = RandomTable(env.num_states(), table_rng);
  QTable copy = q;
  FixedExplorer east(kEast);
  Rng rng = MakeRng(7, 1);
  const TrialOutcome o = RunFixedTrial(env, copy, east, {0.05, 0.95, 100}, rng);
  EXPECT_TRUE(o.reached_goal);
  EXPECT_DOUBLE_EQ(o.gain, std::pow(0.95, o.steps - 1));
  EXPECT_EQ(copy, q);
}

TEST(QLearningTest, HorizonIsRespected) {
  // Random behaviour on the office map rarely finds the goal in 10 steps.
  auto env = Environment::Create(OfficeMap(), OfficeTaskOmega());
  ASSERT_TRUE(env.ok());
  const LearningParams params{0.05, 0.95, 10};
  QTable q(env->num_states());
  Rng rng = MakeRng(8, 0);
  int timeouts = 0;
  for (int k = 0; k < 500; ++k) {
    CountingRandomExplorer e;
    const TrialOutcome o = RunLearningTrial(*env, q, e, params, rng);
    EXPECT_EQ(o.steps, e.calls);
    EXPECT_LE(o.steps, 10);
    EXPECT_GE(o.steps, 1);
    if (o.reached_goal) {
      EXPECT_DOUBLE_EQ(o.gain, std::pow(0.95, o.steps - 1));
      EXPECT_TRUE(env->IsGoal(env->state()));
    } else {
      EXPECT_EQ(o.steps, 10);
      EXPECT_EQ(o.gain, 0.0);
      ++timeouts;
    }
  }
  EXPECT_GT(timeouts, 400);
  // Horizon 1: exactly one step.
  CountingRandomExplorer e;
  EXPECT_EQ(RunLearningTrial(*env, q, e, {0.05, 0.95, 1}, rng).steps, 1);
}

TEST(QLearningTest, LearnRunsTrialsInOrderAndStopsWhenAsked) {
  const GridMap map = Corridor(5);
  Environment env = NoiselessEnv(map, Task{"t", {{5, 1}}});
  QTable q(env.num_states());
  FixedExplorer east(kEast);
  Rng rng = MakeRng(9, 0);
  std::vector<int> reported;
  EXPECT_TRUE(Learn(env, q, east, {}, 6, rng, [&](int k, const TrialOutcome& o) {
    EXPECT_TRUE(o.reached_goal);
    reported.push_back(k);
    return true;
  }));
  EXPECT_EQ(east.begun, (std::vector<int>{0, 1, 2, 3, 4, 5}));
  EXPECT_EQ(reported, east.begun);
  // Stopping after trial 2.
  FixedExplorer again(kEast);
  reported.clear();
  EXPECT_FALSE(Learn(env, q, again, {}, 6, rng, [&](int k, const TrialOutcome&) {
    reported.push_back(k);
    return k < 2;
  }));
  EXPECT_EQ(reported, (std::vector<int>{0, 1, 2}));
  EXPECT_EQ(again.begun, (std::vector<int>{0, 1, 2}));
  // No callback is fine.
  EXPECT_TRUE(Learn(env, q, again, {}, 3, rng, nullptr));
}

TEST(QLearningTest, LearnsCorridorValues) {
  // Q-learning with random behaviour on a noiseless corridor converges to
  // Q(x, East) = gamma^(distance - 1).
  const GridMap map = Corridor(6);
  Environment env = NoiselessEnv(map, Task{"t", {{6, 1}}});
  QTable q(env.num_states());
  auto random = *MakeExplorer(PaperStrategy(StrategyKind::kRandom));
  Rng rng = MakeRng(10, 0);
  Learn(env, q, *random, {0.5, 0.9, 100}, 3000, rng, nullptr);
  for (int x = 1; x <= 5; ++x) {
    EXPECT_NEAR(q.at(map.Index(Cell{x, 1}), kEast), std::pow(0.9, 5 - x), 1e-6) << x;
  }
}

TEST(EvaluationTest, RunningAverage) {
  EXPECT_EQ(RunningAverage({}), std::vector<double>{});
  const std::vector<double> curve = RunningAverage({1, 0, 0, 1, 0.5});
  ASSERT_EQ(curve.size(), 5u);
  EXPECT_DOUBLE_EQ(curve[0], 1.0);
  EXPECT_DOUBLE_EQ(curve[1], 0.5);
  EXPECT_DOUBLE_EQ(curve[2], 1.0 / 3);
  EXPECT_DOUBLE_EQ(curve[3], 0.5);
  EXPECT_DOUBLE_EQ(curve[4], 0.5);
}

TEST(EvaluationTest, GreedyTestOfCorridorPolicy) {
  const GridMap map = Corridor(6);
  Environment env = NoiselessEnv(map, Task{"t", {{6, 1}}});
  QTable east(env.num_states());
  for (int s = 0; s < env.num_states(); ++s) east.at(s, kEast) = 1.0;
  Rng rng = MakeRng(11, 0);
  const LearningParams params{0.05, 0.9, 100};
  const GreedyTest t = TestGreedy(env, east, params, 1000, rng);
  EXPECT_EQ(t.success_rate, 1.0);
  // Starts x = 1..5 uniformly: mean steps 3, mean gain mean of 0.9^(5-x).
  EXPECT_NEAR(t.mean_steps, 3.0, 0.2);
  EXPECT_NEAR(t.mean_gain, (1 + 0.9 + 0.81 + 0.729 + 0.6561) / 5, 0.02);
  // A policy that walks West never arrives: H steps, gain 0.
  QTable west(env.num_states());
  for (int s = 0; s < env.num_states(); ++s) west.at(s, kWest) = 1.0;
  const GreedyTest w = TestGreedy(env, west, params, 50, rng);
  EXPECT_EQ(w.success_rate, 0.0);
  EXPECT_EQ(w.mean_steps, 100.0);
  EXPECT_EQ(w.mean_gain, 0.0);
  const GreedyTest none = TestGreedy(env, east, params, 0, rng);
  EXPECT_EQ(none.mean_steps, 0.0);
}

}  // namespace
}  // namespace policy_reuse
