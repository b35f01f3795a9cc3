// Measuring a policy: the paper's test of a Q snapshot (section 5.2) and the
// running-average learning curve.
#ifndef POLICY_REUSE_COMMON_EVALUATION_H_
#define POLICY_REUSE_COMMON_EVALUATION_H_

#include <vector>

#include "common/environment.h"
#include "common/q_learning.h"
#include "common/q_table.h"
#include "common/random.h"

namespace policy_reuse {

struct GreedyTest {
  double mean_gain = 0;
  double mean_steps = 0;    // Steps per trial; a trial that misses the goal counts H.
  double success_rate = 0;  // Fraction of trials that reached a goal.
};

// Runs `num_trials` fully greedy trials (ties broken at random) of `q`
// without learning.
GreedyTest TestGreedy(Environment& env, const QTable& q, const LearningParams& params,
                      int num_trials, Rng& rng);

// curve[k] = mean gain of trials 0..k.
std::vector<double> RunningAverage(const std::vector<double>& gains);

}  // namespace policy_reuse

#endif  // POLICY_REUSE_COMMON_EVALUATION_H_
