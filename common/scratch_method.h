// `scratch`: learning the new task from scratch, the paper's baseline:
// K_s + K_r trials of Q-learning under config.scratch_strategy (by default
// the paper's epsilon-greedy, greedy probability 0 + 0.0005 per trial). The
// candidates are checked and then ignored; Pi_Omega acts in every trial.
//
// Thread safety and ownership: see reuse_method.h.
#ifndef POLICY_REUSE_COMMON_SCRATCH_METHOD_H_
#define POLICY_REUSE_COMMON_SCRATCH_METHOD_H_

#include <vector>

#include "common/reuse_method.h"

namespace policy_reuse {

class ScratchMethod final : public ReuseMethod {
 public:
  explicit ScratchMethod(MethodConfig config) : ReuseMethod(std::move(config)) {}
  MethodKind kind() const override { return MethodKind::kScratch; }
  absl::StatusOr<MethodRunResult> Run(Environment& env,
                                      const std::vector<const QTable*>& candidates, Rng& rng,
                                      MethodObserver* observer) const override;
};

}  // namespace policy_reuse

#endif  // POLICY_REUSE_COMMON_SCRATCH_METHOD_H_
