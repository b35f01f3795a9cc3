#include "common/bandit.h"

#include <algorithm>
#include <utility>

#include "absl/strings/str_cat.h"
#include "common/method_recorder.h"
#include "common/prq.h"
#include "common/reuse_policies.h"

namespace policy_reuse {

int SuccessiveHalvingRounds(int num_candidates) {
  if (num_candidates <= 0) return 0;
  int rounds = 0;
  while ((1 << rounds) < num_candidates) ++rounds;
  return std::max(1, rounds);
}

int BanditMinSelectionTrials(int num_candidates) {
  return num_candidates * SuccessiveHalvingRounds(num_candidates);
}

absl::StatusOr<MethodRunResult> BanditMethod::Run(Environment& env,
                                                  const std::vector<const QTable*>& candidates,
                                                  Rng& rng, MethodObserver* observer) const {
  if (auto s = CheckCandidates(env, candidates); !s.ok()) return s;
  const MethodConfig& c = config();
  const int n = static_cast<int>(candidates.size());
  MethodRecorder recorder(kind(), n, c.total_trials(), observer);
  if (n == 0) {
    auto explorer = MakeExplorer(c.scratch_strategy);
    if (!explorer.ok()) return explorer.status();
    recorder.SetOneHot(kNewPolicy);
    QTable q(env.num_states());
    Learn(env, q, **explorer, c.learning, c.total_trials(), rng, [&](int, const TrialOutcome& o) {
      return recorder.Record(MethodPhase::kScratch, kNewPolicy, o, q);
    });
    return recorder.Finish({}, {}, -1, std::move(q));
  }
  const int rounds = SuccessiveHalvingRounds(n);
  if (c.selection_trials < BanditMinSelectionTrials(n)) {
    return absl::InvalidArgumentError(
        absl::StrCat("selection_trials (K_s) is ", c.selection_trials,
                     " but the bandit needs at least ", BanditMinSelectionTrials(n), " for ", n,
                     " candidates (one trial each in each of ", rounds, " rounds)"));
  }
  auto policies = ReusePolicies::Create(env, candidates, c, c.bandit.reuse.omega);
  if (!policies.ok()) return policies.status();

  QTable q(env.num_states());
  std::vector<int> alive(n);
  for (int i = 0; i < n; ++i) alive[i] = i;
  recorder.SetLive(alive);
  std::vector<int> dropped_after(n, 0);
  int spent = 0;
  bool cancelled = false;
  for (int r = 0; r < rounds && !cancelled; ++r) {
    const int round_budget = (c.selection_trials - spent) / (rounds - r);
    const int pulls = round_budget / static_cast<int>(alive.size());
    for (int t = 0; t < pulls && !cancelled; ++t) {
      for (const int arm : alive) {
        recorder.SetOneHot(arm);
        const TrialOutcome o =
            policies->RunEpisode(env, q, arm, recorder.trials_done(), c.learning, rng);
        ++spent;
        if (!recorder.Record(MethodPhase::kSelection, arm, o, q)) {
          cancelled = true;
          break;
        }
      }
    }
    if (cancelled) break;
    // Stable, so ties keep the earlier candidate ahead.
    std::stable_sort(alive.begin(), alive.end(), [&](int a, int b) {
      return recorder.running(a).mean() > recorder.running(b).mean();
    });
    const size_t keep = (alive.size() + 1) / 2;
    for (size_t i = keep; i < alive.size(); ++i) {
      dropped_after[alive[i]] = r + 1;
      recorder.CandidateClosed(alive[i]);
    }
    alive.resize(keep);
    std::sort(alive.begin(), alive.end());
    recorder.SetLive(alive);
  }
  std::vector<GainStats> selection(n);
  for (int i = 0; i < n; ++i) selection[i] = recorder.running(i);
  if (cancelled) return recorder.Finish(selection, dropped_after, -1, std::move(q));
  const int chosen = alive.front();
  recorder.Selected(chosen);
  RunPrqEpisodes(env, q, *policies, {chosen, kNewPolicy}, c.bandit.reuse.tau,
                 c.total_trials() - spent, MethodPhase::kReuse, c.learning, recorder, rng);
  return recorder.Finish(selection, dropped_after, chosen, std::move(q));
}

}  // namespace policy_reuse
