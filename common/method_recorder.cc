#include "common/method_recorder.h"

#include <algorithm>
#include <utility>

namespace policy_reuse {

MethodRecorder::MethodRecorder(MethodKind kind, int num_candidates, int total_trials,
                               MethodObserver* observer)
    : n_(num_candidates),
      observer_(observer),
      running_(num_candidates + 1),
      w_(num_candidates + 1, 0.0),
      probabilities_(num_candidates + 1, 0.0) {
  result_.kind = kind;
  result_.trials.reserve(total_trials);
  result_.policy_used.reserve(total_trials);
}

void MethodRecorder::SetOneHot(int policy) {
  std::fill(probabilities_.begin(), probabilities_.end(), 0.0);
  probabilities_[Slot(policy)] = 1.0;
  tau_ = std::numeric_limits<double>::quiet_NaN();
}

bool MethodRecorder::Record(MethodPhase phase, int policy, const TrialOutcome& outcome,
                            const QTable& learning, bool count) {
  const int slot = Slot(policy);
  if (count) {
    running_[slot].Add(outcome.gain);
    w_[slot] = running_[slot].mean();
  }
  const int trial = trials_done();
  result_.trials.push_back(outcome);
  result_.policy_used.push_back(policy);
  if (observer_ == nullptr) return true;
  MethodTrial t;
  t.trial = trial;
  t.phase = phase;
  t.policy = policy;
  t.outcome = outcome;
  t.w = w_;
  t.probabilities = probabilities_;
  t.tau = tau_;
  t.live = live_;
  t.live_version = live_version_;
  t.learning = &learning;
  if (observer_->OnTrial(t)) return true;
  result_.cancelled = true;
  return false;
}

void MethodRecorder::Selected(int chosen) {
  if (observer_ != nullptr) observer_->OnSelected(chosen);
}

void MethodRecorder::CandidateClosed(int candidate) {
  if (observer_ != nullptr) observer_->OnCandidateClosed(candidate, trials_done());
}

PolicyReport MethodRecorder::Report(int policy, const GainStats& stats, int dropped_after_round) {
  PolicyReport r;
  r.policy = policy;
  r.w = stats.mean();
  r.trials = stats.count();
  r.interval95 = stats.Interval95();
  r.dropped_after_round = dropped_after_round;
  return r;
}

MethodRunResult MethodRecorder::Finish(const std::vector<GainStats>& candidate_stats,
                                       const std::vector<int>& dropped_after_round, int chosen,
                                       QTable learned) {
  MethodRunResult result = std::move(result_);
  result.candidates.clear();
  for (int i = 0; i < n_; ++i) {
    const int dropped = dropped_after_round.empty() ? 0 : dropped_after_round[i];
    result.candidates.push_back(Report(i, candidate_stats[i], dropped));
  }
  result.new_policy = Report(kNewPolicy, running_[n_]);
  result.chosen = chosen;
  result.learned = std::move(learned);
  return result;
}

}  // namespace policy_reuse
