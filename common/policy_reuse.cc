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

namespace {

// One learning process of a run: pi-reuse of one candidate (while selecting,
// or in the reuse phase) or learning from scratch. A run is a sequence of
// them, trials [begin, begin + length) of the whole run.
struct Segment {
  ReusePhase phase;
  int candidate;  // -1 from scratch.
  int begin;
  int length;
};

std::vector<Segment> PlanSegments(int num_candidates, const PolicyReuseConfig& config) {
  const int n = num_candidates;
  if (n == 0) {
    return {{ReusePhase::kScratch, -1, 0, config.selection_trials + config.reuse_trials}};
  }
  std::vector<Segment> plan;
  plan.reserve(n + 1);
  const int per_candidate = config.selection_trials / n;
  for (int i = 0; i < n; ++i) {
    plan.push_back({ReusePhase::kSelection, i, i * per_candidate, per_candidate});
  }
  plan.push_back({ReusePhase::kReuse, -1, n * per_candidate,
                  config.reuse_trials + config.selection_trials % n});
  return plan;
}

// The candidate with the highest W; ties go to the earlier one, so the
// choice is deterministic.
int ChooseBest(const std::vector<double>& similarity) {
  int chosen = -1;
  for (int i = 0; i < static_cast<int>(similarity.size()); ++i) {
    if (chosen < 0 || similarity[i] > similarity[chosen]) chosen = i;
  }
  return chosen;
}

// The segment a checkpoint stands inside of, or an error when it cannot be
// a checkpoint of this plan.
absl::StatusOr<int> SegmentOfCheckpoint(const std::vector<Segment>& plan,
                                        const PolicyReuseCheckpoint& checkpoint, int num_states) {
  for (int s = 0; s < static_cast<int>(plan.size()); ++s) {
    const Segment& seg = plan[s];
    if (checkpoint.trials_done <= seg.begin || checkpoint.trials_done >= seg.begin + seg.length) {
      continue;
    }
    const size_t scored = seg.phase == ReusePhase::kSelection ? static_cast<size_t>(s)
                          : seg.phase == ReusePhase::kReuse   ? plan.size() - 1
                                                              : 0;
    if (checkpoint.similarity.size() != scored) break;
    if (checkpoint.learning.num_states() != num_states) break;
    return s;
  }
  return absl::InvalidArgumentError(
      absl::StrCat("the checkpoint at trial ", checkpoint.trials_done, " does not fit this run"));
}

}  // namespace

absl::Status CheckCheckpoint(const PolicyReuseCheckpoint& checkpoint, int num_candidates,
                             const PolicyReuseConfig& config, int num_states) {
  auto segment = SegmentOfCheckpoint(PlanSegments(num_candidates, config), checkpoint, num_states);
  if (!segment.ok()) return segment.status();
  Rng probe;
  return LoadRngState(checkpoint.rng_state, probe);
}

absl::StatusOr<PolicyReuseResult> RunPolicyReuse(Environment& env,
                                                 const std::vector<const QTable*>& candidates,
                                                 const PolicyReuseConfig& config, Rng& rng,
                                                 PolicyReuseObserver* observer,
                                                 const PolicyReuseCheckpoint* resume_from) {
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

  const std::vector<Segment> plan = PlanSegments(n, config);
  PolicyReuseResult result;
  result.trials_per_candidate = n > 0 ? config.selection_trials / n : 0;
  result.trials.reserve(static_cast<size_t>(config.selection_trials) + config.reuse_trials);
  int first_segment = 0;
  if (resume_from != nullptr) {
    auto segment = SegmentOfCheckpoint(plan, *resume_from, env.num_states());
    if (!segment.ok()) return segment.status();
    if (auto s = LoadRngState(resume_from->rng_state, rng); !s.ok()) return s;
    first_segment = *segment;
    result.similarity = resume_from->similarity;
  }

  for (int s = first_segment; s < static_cast<int>(plan.size()); ++s) {
    Segment seg = plan[s];
    const bool resumed = resume_from != nullptr && s == first_segment;
    if (seg.phase == ReusePhase::kReuse) {
      result.chosen = ChooseBest(result.similarity);
      seg.candidate = result.chosen;
      if (observer && !resumed) observer->OnSelected(result.chosen);
    }
    auto explorer = seg.phase == ReusePhase::kScratch
                        ? MakeExplorer(config.scratch_strategy)
                        : MakeExplorer(pi_reuse, candidates[seg.candidate], env.num_states());
    if (!explorer.ok()) return explorer.status();
    QTable q = resumed ? resume_from->learning : QTable(env.num_states());
    double gain = resumed ? resume_from->segment_gain : 0.0;
    const int first_trial = resumed ? resume_from->trials_done - seg.begin : 0;
    const bool completed = Learn(
        env, q, **explorer, config.learning, seg.length, rng,
        [&](int k, const TrialOutcome& o) {
          gain += o.gain;
          const int trial = seg.begin + k;
          result.trials.push_back(o);
          if (observer == nullptr) return true;
          if (!observer->OnTrialWithTable(seg.phase, seg.candidate, trial, k, o, q)) return false;
          if (k + 1 < seg.length && observer->WantsCheckpoint(trial + 1)) {
            observer->OnCheckpoint({trial + 1, result.similarity, gain, q, SaveRngState(rng)});
          }
          return true;
        },
        first_trial);
    if (seg.phase != ReusePhase::kSelection) result.learned = std::move(q);
    if (!completed) {
      result.cancelled = true;
      return result;
    }
    if (seg.phase == ReusePhase::kSelection) {
      const double w = seg.length > 0 ? gain / seg.length : 0.0;
      result.similarity.push_back(w);
      if (observer) observer->OnCandidateScored(seg.candidate, w);
    }
  }
  return result;
}

}  // namespace policy_reuse
