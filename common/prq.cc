#include "common/prq.h"

#include <utility>

#include "common/softmax.h"

namespace policy_reuse {

bool RunPrqEpisodes(Environment& env, QTable& q, ReusePolicies& policies,
                    const std::vector<int>& active, const TauSchedule& tau, int episodes,
                    MethodPhase phase, const LearningParams& params, MethodRecorder& recorder,
                    Rng& rng) {
  std::vector<double> w(active.size());
  std::vector<double> p(active.size());
  std::vector<int> live(active.size());
  for (size_t a = 0; a < active.size(); ++a) live[a] = recorder.Slot(active[a]);
  recorder.SetLive(std::move(live));
  for (int k = 0; k < episodes; ++k) {
    for (size_t a = 0; a < active.size(); ++a) w[a] = recorder.w()[recorder.Slot(active[a])];
    const double tau_k = tau.At(k);
    SoftmaxProbabilities(w, tau_k, p);
    recorder.SetTau(tau_k);
    std::vector<double>& streamed = recorder.probabilities();
    std::fill(streamed.begin(), streamed.end(), 0.0);
    for (size_t a = 0; a < active.size(); ++a) streamed[recorder.Slot(active[a])] = p[a];
    const int policy = active[DrawIndex(p, rng)];
    const TrialOutcome o = policies.RunEpisode(env, q, policy, recorder.trials_done(), params, rng);
    if (!recorder.Record(phase, policy, o, q)) return false;
  }
  return true;
}

absl::StatusOr<MethodRunResult> PrqMethod::Run(Environment& env,
                                               const std::vector<const QTable*>& candidates,
                                               Rng& rng, MethodObserver* observer) const {
  if (auto s = CheckCandidates(env, candidates); !s.ok()) return s;
  auto policies = ReusePolicies::Create(env, candidates, config(), config().prq.omega);
  if (!policies.ok()) return policies.status();
  const int n = static_cast<int>(candidates.size());
  MethodRecorder recorder(kind(), n, config().total_trials(), observer);
  std::vector<int> active;
  active.reserve(n + 1);
  for (int i = 0; i < n; ++i) active.push_back(i);
  active.push_back(kNewPolicy);
  QTable q(env.num_states());
  RunPrqEpisodes(env, q, *policies, active, config().prq.tau, config().total_trials(),
                 MethodPhase::kReuse, config().learning, recorder, rng);
  std::vector<GainStats> stats(n);
  int chosen = -1;
  for (int i = 0; i < n; ++i) {
    stats[i] = recorder.running(i);
    if (chosen < 0 || stats[i].mean() > stats[chosen].mean()) chosen = i;
  }
  return recorder.Finish(stats, {}, chosen, std::move(q));
}

}  // namespace policy_reuse
