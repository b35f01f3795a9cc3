#include "common/reuse_policies.h"

#include <utility>

namespace policy_reuse {

absl::StatusOr<ReusePolicies> ReusePolicies::Create(const Environment& env,
                                                    const std::vector<const QTable*>& candidates,
                                                    const MethodConfig& config,
                                                    const StrategySpec& omega) {
  if (omega.kind != StrategyKind::kGreedy && omega.kind != StrategyKind::kEpsilonGreedy) {
    return absl::InvalidArgumentError("Pi_Omega's strategy must be greedy or epsilon-greedy");
  }
  ReusePolicies policies;
  StrategySpec pi_reuse = PaperStrategy(StrategyKind::kPiReuse);
  pi_reuse.psi = config.psi;
  pi_reuse.upsilon = config.upsilon;
  for (const QTable* past : candidates) {
    auto explorer = MakeExplorer(pi_reuse, past, env.num_states());
    if (!explorer.ok()) return explorer.status();
    policies.past_.push_back(*std::move(explorer));
  }
  auto explorer = MakeExplorer(omega);
  if (!explorer.ok()) return explorer.status();
  policies.omega_ = *std::move(explorer);
  return policies;
}

TrialOutcome ReusePolicies::RunEpisode(Environment& env, QTable& q, int policy, int episode,
                                       const LearningParams& params, Rng& rng) {
  Explorer& explorer = policy == kNewPolicy ? *omega_ : *past_[policy];
  explorer.BeginTrial(episode);
  return RunLearningTrial(env, q, explorer, params, rng);
}

}  // namespace policy_reuse
