// Off-policy Q-learning over trials (Watkins), the learner of the paper.
//
// A trial starts at a random state and runs until a goal is entered or the
// horizon H is reached. Each step the explorer picks an action and the
// update Q(s,a) += alpha * (r + gamma * max_a' Q(s',a') - Q(s,a)) follows; a
// goal is absorbing, so its successor value is 0. The trial's gain is
// equation 1 of the paper: sum over steps h = 0.. of gamma^h * r_h.
#ifndef POLICY_REUSE_COMMON_Q_LEARNING_H_
#define POLICY_REUSE_COMMON_Q_LEARNING_H_

#include <functional>

#include "absl/status/status.h"
#include "common/environment.h"
#include "common/exploration.h"
#include "common/q_table.h"
#include "common/random.h"

namespace policy_reuse {

struct LearningParams {
  double alpha = 0.05;
  double gamma = 0.95;
  int horizon = 100;  // H: the most steps in one trial.
};

// Errors name the parameter: alpha in (0, 1], gamma in [0, 1], horizon in
// [1, kMaxHorizon].
inline constexpr int kMaxHorizon = 100000;
absl::Status ValidateLearningParams(const LearningParams& params);

struct TrialOutcome {
  double gain = 0;
  int steps = 0;
  bool reached_goal = false;
};

// Runs one learning trial from a fresh start, updating `q` after every step.
TrialOutcome RunLearningTrial(Environment& env, QTable& q, Explorer& explorer,
                              const LearningParams& params, Rng& rng);

// Runs one trial from a fresh start without changing `q` (greedy tests).
TrialOutcome RunFixedTrial(Environment& env, const QTable& q, Explorer& explorer,
                           const LearningParams& params, Rng& rng);

// Called after each trial with its index (from 0) and outcome; returning
// false stops learning early (the caller is cancelling).
using TrialCallback = std::function<bool(int trial, const TrialOutcome& outcome)>;

// Runs learning trials first_trial .. num_trials - 1, calling
// explorer.BeginTrial(k) before trial k (a process resumed at first_trial > 0
// goes on as if trials 0 .. first_trial - 1 had just run). Returns false
// when the callback stopped it.
bool Learn(Environment& env, QTable& q, Explorer& explorer, const LearningParams& params,
           int num_trials, Rng& rng, const TrialCallback& on_trial, int first_trial = 0);

}  // namespace policy_reuse

#endif  // POLICY_REUSE_COMMON_Q_LEARNING_H_
