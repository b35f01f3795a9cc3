// The policy-choice rule of PRQ-learning (Fernandez & Veloso, "Probabilistic
// Policy Reuse in a Reinforcement Learning Agent", AAMAS 2006): before each
// episode, policy j of {Pi_1..Pi_n, Pi_Omega} is drawn with probability
//
//   P(j) = exp(tau * W_j) / sum_p exp(tau * W_p),
//
// W_j the mean gain of the episodes that used j so far (0 before any), and
// tau a temperature that starts at tau_0 and grows by delta_tau per episode:
// tau_k = tau_0 + k * delta_tau for episode k (from 0). At tau = 0 every
// policy is equally likely; as tau grows the choice becomes greedy in W.
//
// Thread safety: pure functions.
#ifndef POLICY_REUSE_COMMON_SOFTMAX_H_
#define POLICY_REUSE_COMMON_SOFTMAX_H_

#include <span>
#include <vector>

#include "common/random.h"

namespace policy_reuse {

// The temperature schedule. Defaults are the and the 2006 paper's.
struct TauSchedule {
  double start = 0.0;  // tau_0.
  double step = 0.05;  // delta_tau, per episode.

  // tau of episode `episode` (from 0): start + episode * step.
  double At(int episode) const { return start + episode * step; }
};

// P(j) for every j, into `out` (resized to w.size()). Computed with the
// largest tau * W_j subtracted first, so no exp overflows whatever tau is;
// the result sums to 1 up to rounding. Empty `w` gives an empty `out`.
void SoftmaxProbabilities(std::span<const double> w, double tau, std::vector<double>& out);

// An index drawn with the given probabilities (which sum to 1), one uniform
// draw from `rng`: the first j whose cumulative probability exceeds it, the
// last index with a non-zero probability if rounding leaves it short.
int DrawIndex(std::span<const double> probabilities, Rng& rng);

}  // namespace policy_reuse

#endif  // POLICY_REUSE_COMMON_SOFTMAX_H_
