// Learning a task's optimal policy by Q-learning, for use as a past policy.
//
// The paper assumes the library holds optimal policies of past tasks. This
// learns one with off-policy Q-learning under uniformly random behaviour
// (every state-action pair keeps being visited) and a stepwise-decreasing
// learning rate, so the table settles instead of oscillating with the noise.
#ifndef POLICY_REUSE_COMMON_CONVERGED_POLICY_H_
#define POLICY_REUSE_COMMON_CONVERGED_POLICY_H_

#include <cstdint>
#include <vector>

#include "common/environment.h"
#include "common/q_learning.h"
#include "common/q_table.h"

namespace policy_reuse {

struct ConvergenceSchedule {
  std::vector<double> alphas = {0.2, 0.05, 0.01, 0.002};
  int trials_per_alpha = 20000;
  double gamma = 0.95;
  int horizon = 100;
};

// Deterministic in `seed`.
QTable LearnConvergedPolicy(const Environment& env, uint64_t seed,
                            const ConvergenceSchedule& schedule = {});

}  // namespace policy_reuse

#endif  // POLICY_REUSE_COMMON_CONVERGED_POLICY_H_
