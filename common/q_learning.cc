#include "common/q_learning.h"

#include "absl/strings/str_cat.h"

namespace policy_reuse {

absl::Status ValidateLearningParams(const LearningParams& params) {
  if (!(params.alpha > 0.0 && params.alpha <= 1.0)) {
    return absl::InvalidArgumentError(
        absl::StrCat("alpha is ", params.alpha, "; it must be in (0, 1]"));
  }
  if (!(params.gamma >= 0.0 && params.gamma <= 1.0)) {
    return absl::InvalidArgumentError(
        absl::StrCat("gamma is ", params.gamma, "; it must be in [0, 1]"));
  }
  if (params.horizon < 1 || params.horizon > kMaxHorizon) {
    return absl::InvalidArgumentError(
        absl::StrCat("horizon is ", params.horizon, "; it must be in [1, ", kMaxHorizon, "]"));
  }
  return absl::OkStatus();
}

namespace {

// One loop for both kinds of trial; kLearn is a template argument so the
// greedy tests pay nothing for the update they skip.
template <bool kLearn, typename Table>
TrialOutcome RunTrialImpl(Environment& env, Table& q, Explorer& explorer,
                          const LearningParams& params, Rng& rng) {
  TrialOutcome outcome;
  int state = env.Reset(rng);
  double discount = 1.0;
  for (int h = 0; h < params.horizon; ++h) {
    const Action action = explorer.Choose(q, state, rng);
    const StepResult step = env.Step(action, rng);
    if constexpr (kLearn) {
      const double successor = step.terminal ? 0.0 : q.MaxValue(step.state);
      double& value = q.at(state, action);
      value += params.alpha * (step.reward + params.gamma * successor - value);
    }
    outcome.gain += discount * step.reward;
    discount *= params.gamma;
    outcome.steps = h + 1;
    state = step.state;
    if (step.terminal) {
      outcome.reached_goal = true;
      break;
    }
  }
  return outcome;
}

}  // namespace

TrialOutcome RunLearningTrial(Environment& env, QTable& q, Explorer& explorer,
                              const LearningParams& params, Rng& rng) {
  return RunTrialImpl<true>(env, q, explorer, params, rng);
}

TrialOutcome RunFixedTrial(Environment& env, const QTable& q, Explorer& explorer,
                           const LearningParams& params, Rng& rng) {
  return RunTrialImpl<false>(env, q, explorer, params, rng);
}

bool Learn(Environment& env, QTable& q, Explorer& explorer, const LearningParams& params,
           int num_trials, Rng& rng, const TrialCallback& on_trial, int first_trial) {
  for (int k = first_trial; k < num_trials; ++k) {
    explorer.BeginTrial(k);
    const TrialOutcome outcome = RunLearningTrial(env, q, explorer, params, rng);
    if (on_trial && !on_trial(k, outcome)) return false;
  }
  return true;
}

}  // namespace policy_reuse
