// A cheap ranking of a library of past policies before any trial is spent,
// so that a budgeted method (reuse_method.h) runs on the top m only: the
// way a library of 10,000 policies is searched with K_s = 100 trials.
//
// What ranks an entry, in this order (the first difference decides):
//   1. labels: how many of the labels the user named it carries (more
//      first); only when labels are named;
//   2. a stored similarity (a measured W of pi-reuse of the policy on this
//      task, e.g. a column of similarity_matrix.h), higher first; entries
//      with one come before entries without, a measurement outranking an
//      estimate;
//   3. goal distance: the mean, over the entry's goal cells, of the
//      shortest-path distance (4-connected moves through free cells) to the
//      nearest goal of the new task, shorter first; unknown (no goals) or
//      unreachable is +infinity;
//   4. the library order.
// Entries of another domain (a Q table of another number of states) are
// never considered. A library no larger than m is taken whole, in its own
// order, with no ranking: the budget fits every policy.
//
// Cost: one breadth-first search over the map, O(cells), then O(goals) per
// entry and a partial sort, O(N log m) for N entries: about 0.15 ms for
// 10,000 entries on the office map (BM_PriorRank in bench/core_bench.cc),
// where one trial of pi-reuse costs about 2 microseconds and scoring the
// whole library with table2 would take at least 10,000 trials (20 ms).
//
// Thread safety: pure functions. Errors: INVALID_ARGUMENT when the task is
// not valid on the map or m < 1.
#ifndef POLICY_REUSE_COMMON_LIBRARY_PRIOR_H_
#define POLICY_REUSE_COMMON_LIBRARY_PRIOR_H_

#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "common/environment.h"
#include "common/grid_map.h"
#include "common/q_table.h"
#include "common/random.h"
#include "common/reuse_method.h"
#include "common/task.h"

namespace policy_reuse {

// What the prior knows of one policy without loading its Q table.
struct LibraryEntry {
  std::string id;
  int num_states = 0;       // Of its Q table: its domain's size.
  std::vector<Cell> goals;  // Its task's goals; empty when unknown.
  std::vector<std::string> labels;
  std::optional<double> stored_similarity;
};

struct PriorConfig {
  // m, the most candidates the method gets; 0: from the budget,
  // max(1, K_s / min_trials_per_candidate).
  int max_candidates = 0;
  // Table 2 with the paper's K_s = 100 gives each of its 4 candidates 25.
  int min_trials_per_candidate = 25;
  // Labels the user named (exact strings, e.g. "team=nav").
  std::vector<std::string> labels;
  bool use_stored_similarity = true;
  bool use_goal_distance = true;
};

// m for a run of `config` (see PriorConfig::max_candidates); for the
// bandit, also no more than its K_s fits (BanditMinSelectionTrials).
int PriorCandidateCount(const MethodConfig& config, const PriorConfig& prior);

struct RankedEntry {
  int entry = 0;  // Index into the library.
  double goal_distance = 0;
  std::optional<double> stored_similarity;
  int labels_matched = 0;
  std::string reason;  // Why it was considered, for the job's report.
};

struct PriorRanking {
  std::vector<RankedEntry> considered;  // Best first; the method's candidates, in order.
  int library_size = 0;
  int other_domain = 0;    // Entries never considered: another domain.
  int not_considered = 0;  // Same domain, ranked below the top m.
  bool ranked = false;     // False when the library fitted m whole.
  std::string summary;     // One line: how many, by what.
};

// Shortest-path distances (4-connected, through free cells) from every
// cell to the nearest goal of `task`; -1 for walls and unreachable cells.
std::vector<int> GoalDistances(const GridMap& map, const Task& task);

absl::StatusOr<PriorRanking> RankLibrary(const GridMap& map, const Task& task,
                                         const std::vector<LibraryEntry>& library,
                                         const PriorConfig& config, int m);

// Loads entry `entry`'s Q table; the pointer must stay valid for the run.
using PolicyLoader = std::function<absl::StatusOr<const QTable*>(int entry)>;

struct LibraryRunResult {
  PriorRanking prior;
  // Its candidate i is prior.considered[i].
  MethodRunResult run;
};

// The default way to reuse a library of any size: RankLibrary with m =
// PriorCandidateCount, load the considered entries, run the method on them.
absl::StatusOr<LibraryRunResult> RunOnLibrary(Environment& env, const Task& task,
                                              const std::vector<LibraryEntry>& library,
                                              const PolicyLoader& load, const MethodConfig& config,
                                              const PriorConfig& prior, Rng& rng,
                                              MethodObserver* observer = nullptr);

}  // namespace policy_reuse

#endif  // POLICY_REUSE_COMMON_LIBRARY_PRIOR_H_
