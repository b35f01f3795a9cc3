// `prq`: PRQ-learning (Fernandez & Veloso, "Probabilistic Policy Reuse in a
// Reinforcement Learning Agent", AAMAS 2006).
//
// For K_s + K_r episodes k = 0, 1, ...: draw the acting policy j among the
// candidates Pi_1..Pi_n and Pi_Omega with the softmax of softmax.h,
// P(j) = exp(tau_k W_j) / sum_p exp(tau_k W_p), tau_k = tau_0 + k delta_tau
// (defaults 0 and 0.05); run one episode with it: pi-reuse of Pi_j (Table 1,
// psi and upsilon as configured) if a candidate, else Pi_Omega itself,
// greedy by default (config.prq.omega); every episode updates Pi_Omega's one
// Q table, whoever acts; then W_j becomes the mean gain of the episodes j
// acted in. Each episode costs one uniform draw for the choice before the
// episode's own draws.
//
// Reports: a candidate's report covers every episode it acted in; chosen is
// the candidate of highest W at the end (earliest on ties; -1 with none).
//
// Thread safety and ownership: see reuse_method.h.
#ifndef POLICY_REUSE_COMMON_PRQ_H_
#define POLICY_REUSE_COMMON_PRQ_H_

#include <vector>

#include "common/method_recorder.h"
#include "common/reuse_method.h"
#include "common/reuse_policies.h"

namespace policy_reuse {

class PrqMethod final : public ReuseMethod {
 public:
  explicit PrqMethod(MethodConfig config) : ReuseMethod(std::move(config)) {}
  MethodKind kind() const override { return MethodKind::kPrq; }
  absl::StatusOr<MethodRunResult> Run(Environment& env,
                                      const std::vector<const QTable*>& candidates, Rng& rng,
                                      MethodObserver* observer) const override;
};

// The PRQ episode loop, shared with the bandit's reuse phase: `episodes`
// episodes over the policies in `active` (candidate numbers and/or
// kNewPolicy; the others get probability 0), W read from and written to
// `recorder`'s running statistics, tau from `tau` counted from the loop's
// first episode. Episode numbers for the strategies' schedules continue
// from recorder.trials_done(). False when the observer cancelled.
bool RunPrqEpisodes(Environment& env, QTable& q, ReusePolicies& policies,
                    const std::vector<int>& active, const TauSchedule& tau, int episodes,
                    MethodPhase phase, const LearningParams& params, MethodRecorder& recorder,
                    Rng& rng);

}  // namespace policy_reuse

#endif  // POLICY_REUSE_COMMON_PRQ_H_
