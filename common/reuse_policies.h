// The explorers of the policies a method can act with in one episode: for
// each candidate Pi_i, pi-reuse of it (Table 1, psi and upsilon from the
// config), and for Pi_Omega its own strategy (greedy or epsilon-greedy on
// the Q table being learned). All of them act on, and Q-learning updates,
// one Q table: Pi_Omega's. Shared by prq and bandit.
//
// Ownership: borrows the candidates, which must outlive it. Thread safety:
// one per run.
#ifndef POLICY_REUSE_COMMON_REUSE_POLICIES_H_
#define POLICY_REUSE_COMMON_REUSE_POLICIES_H_

#include <memory>
#include <vector>

#include "absl/status/statusor.h"
#include "common/environment.h"
#include "common/exploration.h"
#include "common/q_learning.h"
#include "common/q_table.h"
#include "common/reuse_method.h"

namespace policy_reuse {

class ReusePolicies {
 public:
  // INVALID_ARGUMENT when `omega` is neither greedy nor epsilon-greedy, or
  // an explorer cannot be made (see MakeExplorer).
  static absl::StatusOr<ReusePolicies> Create(const Environment& env,
                                              const std::vector<const QTable*>& candidates,
                                              const MethodConfig& config,
                                              const StrategySpec& omega);

  // One learning episode (trial) of `policy` (a candidate or kNewPolicy),
  // numbered `episode` within the run (the schedules' trial), updating `q`.
  TrialOutcome RunEpisode(Environment& env, QTable& q, int policy, int episode,
                          const LearningParams& params, Rng& rng);

 private:
  std::vector<std::unique_ptr<Explorer>> past_;
  std::unique_ptr<Explorer> omega_;
};

}  // namespace policy_reuse

#endif  // POLICY_REUSE_COMMON_REUSE_POLICIES_H_
