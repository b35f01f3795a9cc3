// `table2`: the paper's Policy Reuse algorithm (Table 2) behind the
// ReuseMethod interface. It runs RunPolicyReuse (policy_reuse.h) itself, so
// its trials, choice and learned policy are those of RunPolicyReuse with
// Table2Config(config) and the same generator, bit for bit.
//
// What it reports: in selection, the candidate being scored acts, W is the
// scores so far (a candidate's W moves while it is scored); in reuse, the
// chosen candidate acts (pi-reuse of it) and W no longer changes. A
// candidate's report covers its K_s / n selection trials. Pi_Omega acts
// alone only with no candidate (learning from scratch).
//
// Thread safety and ownership: see reuse_method.h.
#ifndef POLICY_REUSE_COMMON_TABLE2_METHOD_H_
#define POLICY_REUSE_COMMON_TABLE2_METHOD_H_

#include <vector>

#include "common/reuse_method.h"

namespace policy_reuse {

class Table2Method final : public ReuseMethod {
 public:
  explicit Table2Method(MethodConfig config) : ReuseMethod(std::move(config)) {}
  MethodKind kind() const override { return MethodKind::kTable2; }
  absl::StatusOr<MethodRunResult> Run(Environment& env,
                                      const std::vector<const QTable*>& candidates, Rng& rng,
                                      MethodObserver* observer) const override;
};

}  // namespace policy_reuse

#endif  // POLICY_REUSE_COMMON_TABLE2_METHOD_H_
