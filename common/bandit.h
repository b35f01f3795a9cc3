// `bandit`: selection as best-arm identification within the budget K_s, by
// successive halving (Karnin, Koren & Somekh, "Almost Optimal Exploration in
// Multi-Armed Bandits", ICML 2013), then PRQ-learning over the chosen policy
// and Pi_Omega. docs/methods.md says why successive halving rather than
// UCB or LUCB.
//
// Selection: the arms are the candidates Pi_1..Pi_n; a pull is one pi-reuse
// episode (Table 1) that, unlike table2's, updates Pi_Omega's one Q table,
// which all arms share, so no selection trial is wasted. There are
// R = max(1, ceil(log2 n)) rounds; round r (from 0) spends
// floor(B_r / (R - r)) trials, B_r the budget left, as the same number of
// pulls of every surviving arm, in turns (arm a, b, c, a, b, c, ...) so that
// all arms see a Q table of the same age. After each round the better half
// (ceil) by W, the mean gain of all the arm's pulls so far, survives (ties
// to the earlier candidate); the rest are dropped. The last survivor is
// chosen. Trials the floors leave over go to the reuse phase, so the run
// always has K_s + K_r trials.
//
// Reuse: K_r (plus the leftover) episodes of RunPrqEpisodes (prq.h) over
// the chosen candidate and Pi_Omega, tau from config.bandit.reuse.tau
// restarting at tau_0, the chosen candidate's W carried over from selection
// and Pi_Omega's starting at 0, Pi_Omega acting as config.bandit.reuse.omega.
//
// With no candidate it learns from scratch (config.scratch_strategy) for
// K_s + K_r trials, as table2 does.
//
// Reports: a candidate's report covers its selection pulls only, with the
// round after which it was dropped.
//
// Errors: INVALID_ARGUMENT when K_s < n * R (every arm needs a pull in
// every round), besides the checks of reuse_method.h.
//
// Thread safety and ownership: see reuse_method.h.
#ifndef POLICY_REUSE_COMMON_BANDIT_H_
#define POLICY_REUSE_COMMON_BANDIT_H_

#include <vector>

#include "common/reuse_method.h"

namespace policy_reuse {

// R for n arms: max(1, ceil(log2 n)); 0 for n = 0.
int SuccessiveHalvingRounds(int num_candidates);

// The smallest K_s that fits n candidates: n * R.
int BanditMinSelectionTrials(int num_candidates);

class BanditMethod final : public ReuseMethod {
 public:
  explicit BanditMethod(MethodConfig config) : ReuseMethod(std::move(config)) {}
  MethodKind kind() const override { return MethodKind::kBandit; }
  absl::StatusOr<MethodRunResult> Run(Environment& env,
                                      const std::vector<const QTable*>& candidates, Rng& rng,
                                      MethodObserver* observer) const override;
};

}  // namespace policy_reuse

#endif  // POLICY_REUSE_COMMON_BANDIT_H_
