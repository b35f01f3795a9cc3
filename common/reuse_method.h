// One interface for the ways a new task can be learned from a library of
// past policies: the paper's Table 2 (`table2`), PRQ-learning (`prq`),
// best-arm selection by successive halving (`bandit`) and learning from
// scratch (`scratch`). docs/methods.md describes each, with its defaults
// and measured comparison.
//
// A method runs on one environment (the new task Omega) with candidates
// Pi_1..Pi_n (Q tables of the same domain, possibly none) and one random
// generator, and reports as it goes what a server streams per trial: which
// policy acted, every policy's current W and the probabilities it was drawn
// with. At the end it reports per candidate W_i, its number of trials and a
// 95 % interval, and the chosen policy.
//
// Policies are numbered 0..n-1 for the candidates, in the order given, and
// kNewPolicy (-1) for Pi_Omega, the policy being learned.
//
// Typical use:
//   MethodConfig config;            // table2, the paper's K_s = 100, K_r = 1900
//   config.kind = MethodKind::kPrq;
//   auto method = MakeMethod(config);
//   if (!method.ok()) return method.status();
//   Rng rng = MakeRng(seed, 0);
//   auto result = (*method)->Run(env, candidates, rng, &observer);
//
// Errors: MakeMethod answers INVALID_ARGUMENT naming the field on a config
// out of range; Run answers INVALID_ARGUMENT when a candidate is null or of
// another domain (size), or the candidates do not fit the budget (table2
// needs K_s >= n). A cancelled run (the observer returned false) is OK with
// `cancelled` set.
//
// Ownership and thread safety: a method holds only its config; Run is const
// and may be called from several threads at once, each with its own
// environment, generator and observer. Candidates are borrowed for the call.
// Same config, candidates and generator state give the same run, bit for
// bit, on any thread.
#ifndef POLICY_REUSE_COMMON_REUSE_METHOD_H_
#define POLICY_REUSE_COMMON_REUSE_METHOD_H_

#include <cstdint>
#include <limits>
#include <memory>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "common/environment.h"
#include "common/exploration.h"
#include "common/gain_stats.h"
#include "common/policy_reuse.h"
#include "common/q_learning.h"
#include "common/q_table.h"
#include "common/random.h"
#include "common/softmax.h"

namespace policy_reuse {

enum class MethodKind { kTable2, kPrq, kBandit, kScratch };

// "table2", "prq", "bandit", "scratch"; and back (INVALID_ARGUMENT listing
// the names on anything else).
absl::string_view MethodKindName(MethodKind kind);
absl::StatusOr<MethodKind> ParseMethodKind(absl::string_view name);

// The number of Pi_Omega, the policy being learned, among the policies.
inline constexpr int kNewPolicy = -1;

// PRQ-learning's own parameters.
struct PrqOptions {
  TauSchedule tau;  // tau_0 = 0, delta_tau = 0.05 per episode.
  // How Pi_Omega acts in the episodes it is drawn for: greedy on its Q table
  // (ties at random), or epsilon-greedy (StrategyKind::kEpsilonGreedy, its
  // schedule over the run's episodes). Only those two kinds are accepted.
  StrategySpec omega = PaperStrategy(StrategyKind::kGreedy);
};

// The bandit's own parameters (see bandit.h).
struct BanditOptions {
  // After selection, the reuse phase is PRQ-learning over the chosen policy
  // and Pi_Omega, its tau restarting at this schedule.
  PrqOptions reuse;
};

// Everything a method needs. Every default has this one source; the
// table2 defaults are PolicyReuseConfig's.
struct MethodConfig {
  MethodKind kind = MethodKind::kTable2;
  LearningParams learning;
  // pi-reuse (Table 1), for every method that reuses a past policy.
  double psi = PolicyReuseConfig{}.psi;
  double upsilon = PolicyReuseConfig{}.upsilon;
  // K_s and K_r. table2 and bandit select for K_s trials and reuse for K_r;
  // prq and scratch run K_s + K_r episodes in one process.
  int selection_trials = PolicyReuseConfig{}.selection_trials;
  int reuse_trials = PolicyReuseConfig{}.reuse_trials;
  PrqOptions prq;
  BanditOptions bandit;
  // scratch's strategy, and table2's with no candidate: the paper's
  // epsilon-greedy (greedy probability 0 + 0.0005 per trial).
  StrategySpec scratch_strategy = PolicyReuseConfig{}.scratch_strategy;

  int total_trials() const { return selection_trials + reuse_trials; }
};

// Errors name the field (learning parameters, psi/upsilon in [0, 1], trial
// counts in [0, kMaxTrials] in all, tau finite and delta_tau >= 0, the
// strategies' own ranges).
absl::Status ValidateMethodConfig(const MethodConfig& config);

// The config of table2 as RunPolicyReuse takes it.
PolicyReuseConfig Table2Config(const MethodConfig& config);

enum class MethodPhase { kSelection, kReuse, kScratch };
absl::string_view MethodPhaseName(MethodPhase phase);

// One trial as a server streams it. The spans and the table are valid only
// during the OnTrial call.
struct MethodTrial {
  int trial = 0;  // From 0 over the whole run.
  MethodPhase phase = MethodPhase::kScratch;
  int policy = kNewPolicy;  // The policy that acted: a candidate, or kNewPolicy.
  TrialOutcome outcome;
  // After this trial: W_j of candidates 0..n-1, then W_Omega (the mean gain
  // of the episodes Pi_Omega acted alone in; 0 before any).
  std::span<const double> w;
  // The probabilities `policy` was drawn with, in the same order (n + 1):
  // PRQ's softmax; a deterministic choice (table2, the bandit's schedule,
  // scratch) gives 1 to the policy that acted.
  std::span<const double> probabilities;
  // How they were drawn, so that a listener can store a trial compactly and
  // recompute them: PRQ's tau for this episode, the probabilities being
  // SoftmaxProbabilities over the W (before this trial) of the `live`
  // slots, in that order, and 0 elsewhere; NaN when the choice was not
  // drawn (probability 1 for `policy`).
  double tau = std::numeric_limits<double>::quiet_NaN();
  // The policies still in play, as slots (0..n-1 candidates, n Pi_Omega) in
  // the method's order: prq every one; the bandit's selection the arms not
  // dropped, its reuse phase the chosen one and n; empty for table2 and
  // scratch.
  std::span<const int> live;
  // Changes whenever `live` does (it only grows), so a listener can tell
  // without comparing.
  int64_t live_version = 0;
  // The Q table the method is learning after this trial (in table2's
  // selection phase, that of the candidate being scored).
  const QTable* learning = nullptr;
};

class MethodObserver {
 public:
  virtual ~MethodObserver() = default;
  // After every trial, in order. Returning false cancels the run.
  virtual bool OnTrial(const MethodTrial& trial) = 0;
  // When a candidate leaves the selection (the bandit drops it, or table2
  // has scored it): after `trials_so_far` trials of the run.
  virtual void OnCandidateClosed(int /*candidate*/, int /*trials_so_far*/) {}
  // Once, when the method has chosen (table2, bandit at the end of
  // selection; prq and scratch never call it).
  virtual void OnSelected(int /*chosen*/) {}
};

// What the method says of one policy at the end.
struct PolicyReport {
  int policy = kNewPolicy;  // Candidate index, or kNewPolicy.
  double w = 0;             // Mean gain of the trials that used it.
  int trials = 0;
  Interval interval95;
  // The bandit: the round after which it was dropped (from 1), 0 if it
  // never was. table2: 0.
  int dropped_after_round = 0;
};

struct MethodRunResult {
  MethodKind kind = MethodKind::kTable2;
  // One per candidate, in input order. table2 and bandit: the selection
  // trials (the W_i they chose by); prq: every episode the candidate acted.
  std::vector<PolicyReport> candidates;
  // Pi_Omega's own episodes (prq, the bandit's reuse phase, scratch).
  PolicyReport new_policy;
  // table2 and bandit: the candidate selected; prq: the candidate with the
  // highest W (earliest on ties); -1 with no candidate, and for scratch.
  int chosen = -1;
  // Every trial of the run, and the policy that acted in it.
  std::vector<TrialOutcome> trials;
  std::vector<int> policy_used;
  QTable learned;  // Pi_Omega.
  bool cancelled = false;
};

class ReuseMethod {
 public:
  virtual ~ReuseMethod() = default;
  virtual MethodKind kind() const = 0;
  const MethodConfig& config() const { return config_; }

  virtual absl::StatusOr<MethodRunResult> Run(Environment& env,
                                              const std::vector<const QTable*>& candidates,
                                              Rng& rng,
                                              MethodObserver* observer = nullptr) const = 0;

 protected:
  explicit ReuseMethod(MethodConfig config) : config_(std::move(config)) {}

 private:
  MethodConfig config_;
};

// A method for `config.kind`, or the config's validation error.
absl::StatusOr<std::unique_ptr<ReuseMethod>> MakeMethod(const MethodConfig& config);

// Shared by the methods: INVALID_ARGUMENT unless every candidate is non-null
// and has env's number of states, and there are at most kMaxCandidates.
absl::Status CheckCandidates(const Environment& env, const std::vector<const QTable*>& candidates);

}  // namespace policy_reuse

#endif  // POLICY_REUSE_COMMON_REUSE_METHOD_H_
