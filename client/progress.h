// Shows a job's events to a person while it runs.
//
// On a terminal ("live") one status line is redrawn in place with a
// carriage return:
//   [#########...............]  38%   760/2000  REUSE  policies/p1  gain 0.3585  avg 0.2101
// When stdout is a file or pipe, redrawing would only make noise, so a plain
// line is printed every `plain_every` trials and whenever the phase or the
// reused candidate changes. Either way, state changes, each candidate's
// similarity W_i and the selected policy get lines of their own as they
// arrive. A PRQ or bandit trial's line ends with its policy choice
// (ChoiceSummary).
#ifndef POLICY_REUSE_CLIENT_PROGRESS_H_
#define POLICY_REUSE_CLIENT_PROGRESS_H_

#include <chrono>
#include <ostream>
#include <string>

#include "policyreuse/v1/policy_reuse.pb.h"

namespace prclient {

class ProgressDisplay {
 public:
  struct Options {
    bool live = false;
    // K, for the bar and "done/total"; 0 when unknown (no bar).
    int trials_total = 0;
    int plain_every = 100;
    // A job streams thousands of trials a second; redrawing for each would
    // cost more than the job. Live redraws are at most this often, except
    // at phase changes and the last trial.
    std::chrono::milliseconds redraw_interval{100};
  };

  ProgressDisplay(std::ostream& out, Options options);

  void OnEvent(const policyreuse::v1::JobEvent& event);
  // A line of its own, e.g. "reconnecting", kept clear of the live line.
  void Note(const std::string& line);
  // Ends the live line so that what follows starts on a fresh one.
  void Finish();

 private:
  void OnTrial(const policyreuse::v1::TrialEvent& trial);
  // A similarity job's entry: a progress line of entries.
  void OnSimilarityEntry(const policyreuse::v1::SimilarityEntry& entry);
  std::string StatusLine(const policyreuse::v1::TrialEvent& trial) const;
  void ClearLive();

  std::ostream& out_;
  Options options_;
  bool live_line_shown_ = false;
  std::string last_line_;
  std::chrono::steady_clock::time_point last_redraw_{};
  policyreuse::v1::Phase phase_ = policyreuse::v1::PHASE_UNSPECIFIED;
  std::string candidate_;
};

// A PRQ or bandit trial's policy choice in one short piece of a status
// line: tau (when drawn), then the live policies, most probable first (at
// most 4, "+k" for the rest), each as "#i" (candidate i, from 1, in the
// order of spec.candidate_policies) or "new" (Pi_Omega) with its W and
// probability:
//   tau 2.35  [#4 W 0.192 p 0.52, new W 0.301 p 0.41, #1 W 0.050 p 0.05, +2]
std::string ChoiceSummary(const policyreuse::v1::PolicyChoice& choice);

}  // namespace prclient

#endif  // POLICY_REUSE_CLIENT_PROGRESS_H_
