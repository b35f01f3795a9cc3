#include "common/policy_reuse.h"

#include <utility>

#include "absl/strings/str_cat.h"

namespace policy_reuse {

absl::StatusOr<PiReuseResult> PiReuse(Environment& env, const QTable& past,
                                      const StrategySpec& spec, const LearningParams& params,
                                      int num_trials, Rng& rng, const TrialCallback& on_trial) {
  StrategySpec pi_reuse = spec;
  pi_reuse.kind = StrategyKind::kPiReuse;
  auto explorer = MakeExplorer(pi_reuse, &past, env.num_states());
  if (!explorer.ok()) return explorer.status();
  PiReuseResult result;
  result.learned = QTable(env.num_states());
  result.trials.reserve(num_trials);
  double total = 0;
  result.completed = Learn(env, result.learned, **explorer, params, num_trials, rng,
                           [&](int k, const TrialOutcome& o) {
                             result.trials.push_back(o);
                             total += o.gain;
                             return !on_trial || on_trial(k, o);
                           });
  if (!result.trials.empty()) result.average_gain = total / result.trials.size();
  return result;
}

absl::Status ValidatePolicyReuse(const PolicyReuseConfig& config, int num_candidates,
                                 int num_states) {
  if (auto s = ValidateLearningParams(config.learning); !s.ok()) return s;
  if (!(config.psi >= 0.0 && config.psi <= 1.0)) {
    return absl::InvalidArgumentError(
        absl::StrCat("psi is ", config.psi, "; it must be in [0, 1]"));
  }
  if (!(config.upsilon >= 0.0 && config.upsilon <= 1.0)) {
    return absl::InvalidArgumentError(
        absl::StrCat("upsilon is ", config.upsilon, "; it must be in [0, 1]"));
  }
  if (config.selection_trials < 0 || config.reuse_trials < 0) {
    return absl::InvalidArgumentError("selection_trials and reuse_trials must not be negative");
  }
  if (static_cast<int64_t>(config.selection_trials) + config.reuse_trials > kMaxTrials) {
    return absl::InvalidArgumentError(
        absl::StrCat("selection_trials + reuse_trials is ",
                     static_cast<int64_t>(config.selection_trials) + config.reuse_trials,
                     "; at most ", kMaxTrials, " trials are allowed"));
  }
  if (num_candidates > kMaxCandidates) {
    return absl::InvalidArgumentError(
        absl::StrCat(num_candidates, " candidates; at most ", kMaxCandidates, " are allowed"));
  }
  if (num_candidates > 0 && config.selection_trials < num_candidates) {
    return absl::InvalidArgumentError(
        absl::StrCat("selection_trials (K_s) is ", config.selection_trials, " but there are ",
                     num_candidates, " candidates; each candidate needs at least one trial"));
  }
  if (num_states <= 0) return absl::InvalidArgumentError("the domain has no states");
  return absl::OkStatus();
}

absl::StatusOr<PolicyReuseResult> RunPolicyReuse(Environment& env,
                                                 const std::vector<const QTable*>& candidates,
                                                 const PolicyReuseConfig& config, Rng& rng,
                                                 PolicyReuseObserver* observer) {
  const int n = static_cast<int>(candidates.size());
  if (auto s = ValidatePolicyReuse(config, n, env.num_states()); !s.ok()) return s;
  for (int i = 0; i < n; ++i) {
    if (candidates[i] == nullptr || candidates[i]->num_states() != env.num_states()) {
      return absl::InvalidArgumentError(
          absl::StrCat("candidate ", i, " has ", candidates[i] ? candidates[i]->num_states() : 0,
                       " states but the domain has ", env.num_states()));
    }
  }
  StrategySpec pi_reuse = PaperStrategy(StrategyKind::kPiReuse);
  pi_reuse.psi = config.psi;
  pi_reuse.upsilon = config.upsilon;

  PolicyReuseResult result;
  result.trials.reserve(static_cast<size_t>(config.selection_trials) + config.reuse_trials);
  const auto report = [&](ReusePhase phase, int candidate) {
    return [&result, observer, phase, candidate](int k, const TrialOutcome& o) {
      const int trial = static_cast<int>(result.trials.size());
      result.trials.push_back(o);
      return observer == nullptr || observer->OnTrial(phase, candidate, trial, k, o);
    };
  };

  if (n == 0) {
    auto explorer = MakeExplorer(config.scratch_strategy);
    if (!explorer.ok()) return explorer.status();
    result.learned = QTable(env.num_states());
    const int trials = config.selection_trials + config.reuse_trials;
    result.cancelled = !Learn(env, result.learned, **explorer, config.learning, trials, rng,
                              report(ReusePhase::kScratch, -1));
    return result;
  }

  result.trials_per_candidate = config.selection_trials / n;
  double best = 0;
  for (int i = 0; i < n; ++i) {
    auto scored = PiReuse(env, *candidates[i], pi_reuse, config.learning,
                          result.trials_per_candidate, rng, report(ReusePhase::kSelection, i));
    if (!scored.ok()) return scored.status();
    if (!scored->completed) {
      result.cancelled = true;
      return result;
    }
    result.similarity.push_back(scored->average_gain);
    if (observer) observer->OnCandidateScored(i, scored->average_gain);
    // Ties go to the earlier candidate, so the choice is deterministic.
    if (result.chosen < 0 || scored->average_gain > best) {
      result.chosen = i;
      best = scored->average_gain;
    }
  }
  if (observer) observer->OnSelected(result.chosen);

  const int reuse_trials = config.reuse_trials + config.selection_trials % n;
  auto learned = PiReuse(env, *candidates[result.chosen], pi_reuse, config.learning, reuse_trials,
                         rng, report(ReusePhase::kReuse, result.chosen));
  if (!learned.ok()) return learned.status();
  result.cancelled = !learned->completed;
  result.learned = std::move(learned->learned);
  return result;
}

}  // namespace policy_reuse
