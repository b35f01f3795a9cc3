#include "common/evaluation.h"

#include <memory>

namespace policy_reuse {
namespace {

// The greedy policy of a table that does not change during the test: its
// argmax sets are computed once instead of at every step. Draws the same
// random numbers as the greedy strategy, so results are identical.
class FixedGreedyExplorer final : public Explorer {
 public:
  explicit FixedGreedyExplorer(const QTable& q) : masks_(q.num_states()) {
    for (int s = 0; s < q.num_states(); ++s) masks_[s] = q.GreedyMask(s);
  }
  void BeginTrial(int) override {}
  Action Choose(const QTable&, int state, Rng& rng) override {
    return ActionFromMask(masks_[state], rng);
  }

 private:
  std::vector<uint8_t> masks_;
};

}  // namespace

GreedyTest TestGreedy(Environment& env, const QTable& q, const LearningParams& params,
                      int num_trials, Rng& rng) {
  auto greedy = std::make_unique<FixedGreedyExplorer>(q);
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
