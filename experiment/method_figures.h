// The comparison of the reuse methods of issue 8 (docs/methods.md):
// table2 with K_s/K_r = 100/1900 and 400/1600, prq, bandit (K_s = 100) and
// scratch, on a new task Omega with a library of four past policies,
// learning curves (panel a), greedy test gain (b) and greedy test steps
// (b-steps, the paper's unit), mean and standard deviation over runs.
//
//   Figure 7: the office domain (office.h), Omega (12, 15), Pi_1..Pi_4.
//   Figure 8: office-2006 (office_2006.h), Omega (15, 2), past tasks
//             (3, 2), (3, 18), (20, 18), (20, 2).
//
// The library is learned to convergence (LearnConvergedPolicy) from the
// experiment seed, or, with `relearn_library`, once per run from the seed
// and the run, so the spread over runs includes the library's own.
//
// Thread safety: plain functions; they run their work on options.threads.
#ifndef POLICY_REUSE_EXPERIMENT_METHOD_FIGURES_H_
#define POLICY_REUSE_EXPERIMENT_METHOD_FIGURES_H_

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "common/experiment.h"
#include "common/grid_map.h"
#include "common/q_table.h"
#include "common/task.h"
#include "experiment/figure.h"

namespace policy_reuse {

inline constexpr int kMethodFigureNumbers[] = {7, 8};

// The domain and library of a method figure.
struct MethodFigureDomain {
  int number = 7;
  std::string name;  // "office", "office-2006"; prefixes the method names of figure 8.
  const GridMap* map = nullptr;
  Task omega;
  std::vector<Task> past;
};

// Figure `number`'s domain (7 or 8).
MethodFigureDomain MethodFigureDomainFor(int number);

struct MethodFigureOptions {
  int runs = 10;
  uint64_t seed = 1;
  int threads = 0;
  int trials = 2000;
  int test_every = 100;
  int test_trials = 1000;
  bool relearn_library = false;
};

// The seed of past policy i (from 0) of run `run`'s library with
// relearn_library (`run` = -1: the shared library of figure 8; figure 7's
// shared library is the paper figures' Pi_1..Pi_4, PastPolicySeed).
uint64_t LibrarySeed(uint64_t seed, int number, int run, int i);

// The past policies of `domain`, learned in parallel, seeded by `seeds`.
std::vector<QTable> LearnLibrary(const MethodFigureDomain& domain,
                                 const std::vector<uint64_t>& seeds, int threads);

struct MethodFigure {
  Figure figure;
  std::vector<std::unique_ptr<MethodResult>> results;
};

// Runs the comparison. `shared_library` (four policies) is used unless
// options.relearn_library; it may be empty then.
absl::StatusOr<MethodFigure> MakeMethodFigure(const MethodFigureDomain& domain,
                                              const MethodFigureOptions& options,
                                              const std::vector<QTable>& shared_library);

}  // namespace policy_reuse

#endif  // POLICY_REUSE_EXPERIMENT_METHOD_FIGURES_H_
