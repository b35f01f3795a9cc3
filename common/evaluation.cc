#include "common/evaluation.h"

#include <memory>

namespace policy_reuse {

GreedyTest TestGreedy(Environment& env, const QTable& q, const LearningParams& params,
                      int num_trials, Rng& rng) {
  std::unique_ptr<Explorer> greedy = *MakeExplorer(PaperStrategy(StrategyKind::kGreedy));
  GreedyTest test;
  if (num_trials <= 0) return test;
  for (int k = 0; k < num_trials; ++k) {
    const TrialOutcome o = RunFixedTrial(env, q, *greedy, params, rng);
    test.mean_gain += o.gain;
    test.mean_steps += o.steps;
    test.success_rate += o.reached_goal ? 1 : 0;
  }
  test.mean_gain /= num_trials;
  test.mean_steps /= num_trials;
  test.success_rate /= num_trials;
  return test;
}

std::vector<double> RunningAverage(const std::vector<double>& gains) {
  std::vector<double> curve(gains.size());
  double sum = 0;
  for (size_t k = 0; k < gains.size(); ++k) {
    sum += gains[k];
    curve[k] = sum / static_cast<double>(k + 1);
  }
  return curve;
}

}  // namespace policy_reuse
