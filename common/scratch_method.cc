#include "common/scratch_method.h"

#include <utility>

#include "common/method_recorder.h"

namespace policy_reuse {

absl::StatusOr<MethodRunResult> ScratchMethod::Run(Environment& env,
                                                   const std::vector<const QTable*>& candidates,
                                                   Rng& rng, MethodObserver* observer) const {
  if (auto s = CheckCandidates(env, candidates); !s.ok()) return s;
  auto explorer = MakeExplorer(config().scratch_strategy);
  if (!explorer.ok()) return explorer.status();
  const int n = static_cast<int>(candidates.size());
  MethodRecorder recorder(kind(), n, config().total_trials(), observer);
  recorder.SetOneHot(kNewPolicy);
  QTable q(env.num_states());
  Learn(env, q, **explorer, config().learning, config().total_trials(), rng,
        [&](int, const TrialOutcome& o) {
          return recorder.Record(MethodPhase::kScratch, kNewPolicy, o, q);
        });
  return recorder.Finish(std::vector<GainStats>(n), {}, -1, std::move(q));
}

}  // namespace policy_reuse
