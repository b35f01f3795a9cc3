// Experiments in the style of the paper (section 5.2): several independent
// learning processes ("methods") on one task, each repeated over seeded runs,
// reported as learning curves (running average gain) and test curves (a
// greedy test of the Q table every `test_every` trials), mean and standard
// deviation over runs.
//
// kMethod runs are tested as kStrategy ones are: the Q table the method is
// learning at every test_every-th trial (MethodTrial::learning).
//
// Run r of every method draws its learning from stream 2r and its tests from
// stream 2r+1 of the experiment seed, so results are bit-identical for any
// thread count, and methods see common random numbers.
#ifndef POLICY_REUSE_COMMON_EXPERIMENT_H_
#define POLICY_REUSE_COMMON_EXPERIMENT_H_

#include <cstdint>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "common/environment.h"
#include "common/evaluation.h"
#include "common/exploration.h"
#include "common/policy_reuse.h"
#include "common/q_learning.h"
#include "common/q_table.h"
#include "common/reuse_method.h"
#include "common/statistics.h"

namespace policy_reuse {

struct MethodSpec {
  enum class Kind {
    kStrategy,     // Learn from scratch with `strategy`, or pi-reuse of `past`.
    kPolicyReuse,  // Table 2 over `candidates` with `reuse`.
    kMethod,       // A ReuseMethod (reuse_method.h) over `candidates` with `method`.
  };
  std::string name;
  Kind kind = Kind::kStrategy;
  StrategySpec strategy;
  const QTable* past = nullptr;           // For strategy.kind == kPiReuse.
  std::vector<const QTable*> candidates;  // For kPolicyReuse.
  PolicyReuseConfig reuse;                // For kPolicyReuse (its learning is ignored).
  MethodConfig method;                    // For kMethod (its learning is ignored).
  // When not empty, run r uses past_per_run[r] instead of `past` and
  // candidates_per_run[r] instead of `candidates` (a library re-learned for
  // every run); each needs one entry per run.
  std::vector<const QTable*> past_per_run;
  std::vector<std::vector<const QTable*>> candidates_per_run;
};

struct ExperimentOptions {
  int runs = 10;
  int trials = 2000;  // K; for kPolicyReuse, K_s + K_r from `reuse` instead.
  LearningParams learning;
  uint64_t seed = 1;
  int threads = 0;       // 0: one per core.
  int test_every = 100;  // 0: no test curve.
  int test_trials = 1000;
};

struct MethodResult {
  std::string name;
  std::vector<std::vector<double>> gains;  // [run][trial]
  Band learning;                           // Running average gain.
  std::vector<int> test_trials;            // Trial counts at which Q was tested.
  Band test_gain;
  Band test_steps;
  std::vector<int> chosen;  // kPolicyReuse, kMethod: candidate picked per run.
  // kMethod: each candidate's final W per run, [run][candidate].
  std::vector<std::vector<double>> candidate_w;
};

absl::StatusOr<std::vector<MethodResult>> RunExperiment(const Environment& env,
                                                        const std::vector<MethodSpec>& methods,
                                                        const ExperimentOptions& options);

}  // namespace policy_reuse

#endif  // POLICY_REUSE_COMMON_EXPERIMENT_H_
