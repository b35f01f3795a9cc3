#include "common/converged_policy.h"

#include "common/exploration.h"
#include "common/random.h"

namespace policy_reuse {

QTable LearnConvergedPolicy(const Environment& prototype, uint64_t seed,
                            const ConvergenceSchedule& schedule) {
  Environment env = prototype;
  QTable q(env.num_states());
  auto random = *MakeExplorer(PaperStrategy(StrategyKind::kRandom));
  Rng rng = MakeRng(seed, 0);
  for (const double alpha : schedule.alphas) {
    const LearningParams params{alpha, schedule.gamma, schedule.horizon};
    Learn(env, q, *random, params, schedule.trials_per_alpha, rng, nullptr);
  }
  return q;
}

}  // namespace policy_reuse
