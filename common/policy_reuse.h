// pi-reuse (paper, Table 1) and the Policy Reuse algorithm (Table 2).
//
// pi-reuse learns a new task from scratch while biasing exploration with one
// past policy; its average gain W is also the similarity of that past policy
// to the new task (equation 5). Policy Reuse spends K_s trials scoring every
// candidate with pi-reuse, K_s/n each, picks the one with the highest W, and
// learns the new task by pi-reuse of it for K_r trials. Every pi-reuse call
// starts from a fresh, all-zero Q table, as in the paper.
#ifndef POLICY_REUSE_COMMON_POLICY_REUSE_H_
#define POLICY_REUSE_COMMON_POLICY_REUSE_H_

#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "common/environment.h"
#include "common/exploration.h"
#include "common/q_learning.h"
#include "common/q_table.h"
#include "common/random.h"

namespace policy_reuse {

struct PiReuseResult {
  double average_gain = 0;  // W.
  std::vector<TrialOutcome> trials;
  QTable learned;         // Pi_new.
  bool completed = true;  // False when the callback stopped it.
};

// Table 1: K = num_trials, H = params.horizon, psi and upsilon from `spec`
// (whose kind is ignored: this is always pi-reuse).
absl::StatusOr<PiReuseResult> PiReuse(Environment& env, const QTable& past,
                                      const StrategySpec& spec, const LearningParams& params,
                                      int num_trials, Rng& rng,
                                      const TrialCallback& on_trial = nullptr);

struct PolicyReuseConfig {
  LearningParams learning;
  double psi = 1.0;
  double upsilon = 0.95;
  int selection_trials = 100;  // K_s, shared among the candidates.
  int reuse_trials = 1900;     // K_r.
  // With no candidate the new task is learned from scratch for K_s + K_r
  // trials with this strategy.
  StrategySpec scratch_strategy = PaperStrategy(StrategyKind::kEpsilonGreedy);
};

// Caps that keep one request from running for days.
inline constexpr int kMaxTrials = 10'000'000;
inline constexpr int kMaxCandidates = 10'000;

// Errors name the field: learning parameters, psi/upsilon outside [0, 1],
// negative or oversized trial counts, K_s < n (each candidate needs at least
// one trial), candidates whose size differs from the domain's.
absl::Status ValidatePolicyReuse(const PolicyReuseConfig& config, int num_candidates,
                                 int num_states);

enum class ReusePhase { kSelection, kReuse, kScratch };

// Where a run stands between two trials, with everything needed to go on so
// that the rest of the run is exactly what it would have been had it never
// stopped (same trials, same choice, same learned table, bit for bit).
//
// Checkpoints are taken only between two trials of the same pi-reuse (or
// from-scratch) learning process, never at the end of a candidate's scoring
// or of the selection phase, so the phase and the candidate follow from
// `trials_done` alone.
struct PolicyReuseCheckpoint {
  int trials_done = 0;             // Over the whole run, both phases.
  std::vector<double> similarity;  // W_i of every candidate scored so far.
  double segment_gain = 0;         // Sum of gains of the current learning process.
  QTable learning;                 // Its Q table.
  std::string rng_state;           // SaveRngState of the run's generator.
};

// What the algorithm reports as it goes, for progress streams.
class PolicyReuseObserver {
 public:
  virtual ~PolicyReuseObserver() = default;
  // After every trial. `trial` counts from 0 over the whole run (both
  // phases); `phase_trial` from 0 within the phase (and, in selection,
  // within the candidate). `candidate` is -1 when learning from scratch.
  // Returning false cancels the run.
  virtual bool OnTrial(ReusePhase phase, int candidate, int trial, int phase_trial,
                       const TrialOutcome& outcome) = 0;
  // What the run calls after every trial: OnTrial, unless overridden by an
  // observer that also wants `learning`, the Q table being learned after
  // that trial (valid only during the call).
  virtual bool OnTrialWithTable(ReusePhase phase, int candidate, int trial, int phase_trial,
                                const TrialOutcome& outcome, const QTable& /*learning*/) {
    return OnTrial(phase, candidate, trial, phase_trial, outcome);
  }
  // After candidate `candidate` has been scored.
  virtual void OnCandidateScored(int candidate, double similarity) = 0;
  // Once selection is over.
  virtual void OnSelected(int chosen) = 0;
  // Asked after a trial when a checkpoint could be taken before the next
  // one (`trials_done` trials are over); returning true makes the run call
  // OnCheckpoint at once. Both are no-ops by default.
  virtual bool WantsCheckpoint(int /*trials_done*/) { return false; }
  virtual void OnCheckpoint(const PolicyReuseCheckpoint& /*checkpoint*/) {}
};

struct PolicyReuseResult {
  int chosen = -1;                 // Index into the candidates; -1 with none.
  int trials_per_candidate = 0;    // floor(K_s / n).
  std::vector<double> similarity;  // W_i per candidate.
  // Every trial of both phases, in order; after a resume, only the trials
  // run since the checkpoint.
  std::vector<TrialOutcome> trials;
  QTable learned;  // The new policy, from the reuse phase.
  bool cancelled = false;
};

// Table 2 over `candidates` (may be empty). The K_s mod n trials that do not
// divide evenly among the candidates go to the reuse phase, so the run always
// has K_s + K_r trials.
//
// OK when `checkpoint` fits a run over `num_candidates` candidates with
// `config` on a domain of `num_states` states (RunPolicyReuse would accept
// it); INVALID_ARGUMENT otherwise.
absl::Status CheckCheckpoint(const PolicyReuseCheckpoint& checkpoint, int num_candidates,
                             const PolicyReuseConfig& config, int num_states);

// With `resume_from` (a checkpoint of a run with the same environment,
// candidates and config), `rng` is set to the checkpoint's state and the run
// goes on from there; the observer hears only of what follows (trials,
// scores and the selection after the checkpoint). INVALID_ARGUMENT when the
// checkpoint does not fit the run.
absl::StatusOr<PolicyReuseResult> RunPolicyReuse(
    Environment& env, const std::vector<const QTable*>& candidates, const PolicyReuseConfig& config,
    Rng& rng, PolicyReuseObserver* observer = nullptr,
    const PolicyReuseCheckpoint* resume_from = nullptr);

}  // namespace policy_reuse

#endif  // POLICY_REUSE_COMMON_POLICY_REUSE_H_
