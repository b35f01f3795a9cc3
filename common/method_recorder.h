// The bookkeeping every method shares while it runs: each policy's gain
// statistics, the W vector and the probabilities it streams, the trial list
// of the result, and the observer calls. Internal to the methods
// (table2_method.cc, prq.cc, bandit.cc, scratch_method.cc).
//
// Policies are slots 0..n-1 (the candidates) and n (Pi_Omega), the order of
// MethodTrial's spans.
//
// Thread safety: one recorder per run; not shared.
#ifndef POLICY_REUSE_COMMON_METHOD_RECORDER_H_
#define POLICY_REUSE_COMMON_METHOD_RECORDER_H_

#include <cstdint>
#include <limits>
#include <utility>
#include <vector>

#include "common/gain_stats.h"
#include "common/reuse_method.h"

namespace policy_reuse {

class MethodRecorder {
 public:
  // `observer` may be null; `total_trials` only reserves space.
  MethodRecorder(MethodKind kind, int num_candidates, int total_trials, MethodObserver* observer);

  int num_candidates() const { return n_; }
  // The slot of a policy number (kNewPolicy is slot n).
  int Slot(int policy) const { return policy == kNewPolicy ? n_ : policy; }
  int trials_done() const { return static_cast<int>(result_.trials.size()); }

  // The running statistics of slot `slot` that W is read from.
  GainStats& running(int slot) { return running_[slot]; }
  std::vector<double>& w() { return w_; }
  // Probabilities 1 for `policy` and 0 for the rest, into probabilities().
  void SetOneHot(int policy);
  std::vector<double>& probabilities() { return probabilities_; }
  // Streamed with every trial from now on (MethodTrial::tau, ::live):
  // SetOneHot makes the choice undrawn (tau NaN); SetTau after it marks the
  // probabilities as PRQ's softmax at `tau`.
  void SetTau(double tau) { tau_ = tau; }
  void SetLive(std::vector<int> slots) {
    live_ = std::move(slots);
    ++live_version_;
  }

  // Records a trial of `policy`. With `count`, its gain joins the policy's
  // running statistics and W (the caller updates them otherwise). Then tells
  // the observer; false when it cancelled the run (the result says so).
  bool Record(MethodPhase phase, int policy, const TrialOutcome& outcome, const QTable& learning,
              bool count = true);

  void Selected(int chosen);
  void CandidateClosed(int candidate);

  // Makes the result: `candidate_stats` (one per candidate) become the
  // candidates' reports with `dropped_after_round` (may be empty: all 0),
  // the running statistics of Pi_Omega its report.
  MethodRunResult Finish(const std::vector<GainStats>& candidate_stats,
                         const std::vector<int>& dropped_after_round, int chosen, QTable learned);

  // Finish's report of one policy.
  static PolicyReport Report(int policy, const GainStats& stats, int dropped_after_round = 0);

 private:
  int n_;
  MethodObserver* observer_;
  std::vector<GainStats> running_;
  std::vector<double> w_;
  std::vector<double> probabilities_;
  double tau_ = std::numeric_limits<double>::quiet_NaN();
  std::vector<int> live_;
  int64_t live_version_ = 0;
  MethodRunResult result_;
};

}  // namespace policy_reuse

#endif  // POLICY_REUSE_COMMON_METHOD_RECORDER_H_
