// A stored similarity matrix as the library prior's stored similarity
// (library_prior.h): JobSpec.prior_similarity_job names a SUCCEEDED
// similarity job, and one column of its matrix ranks the library.
//
// The column is that of the matrix task with this task's goals (W of
// pi-reuse of each policy on this very task: a measurement) or, when the
// matrix has no such task, of the one whose goals are nearest to this
// task's (mean shortest-path distance, as the prior's goal distance; ties to
// the first): an estimate, on the grounds that tasks with near goals are
// helped by the same policies. Policies not in the matrix get none and rank
// after those with one.
//
// Errors: INVALID_ARGUMENT naming spec.prior_similarity_job when it is
// malformed, unknown, not a similarity job, not SUCCEEDED, or of another
// domain; the store's otherwise. Thread safety: pure functions.
#ifndef POLICY_REUSE_SERVER_SIMILARITY_PRIOR_H_
#define POLICY_REUSE_SERVER_SIMILARITY_PRIOR_H_

#include <map>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "common/grid_map.h"
#include "common/library_prior.h"
#include "common/task.h"
#include "policyreuse/v1/policy_reuse.pb.h"
#include "server/store.h"

namespace policy_reuse::server {

struct StoredColumn {
  // W of pi-reuse on the column's task, by policy name ("policies/{id}").
  std::map<std::string, double> w;
  bool measured = false;  // The column's task is this task.
  // For the prior's summary, e.g. "stored similarity from jobs/5, column
  // policies/omega4 (an estimate: its goals 3.0 cells from this task's)".
  std::string description;
};

// The value of JobSpec.prior_similarity_job that asks for the newest one.
inline constexpr char kLatestSimilarityJob[] = "latest";

// "jobs/{n}" of the newest (highest n) SUCCEEDED similarity job of domain
// `domain_id` whose matrix holds at least one policy still in the domain's
// library (one that holds none could rank nothing). FAILED_PRECONDITION
// naming spec.prior_similarity_job when there is none. Cost: the ids of
// the SUCCEEDED jobs, then one GetJob per job from the newest down to the
// one found, so a domain with many task jobs since its last matrix pays for
// reading them; done once per submission.
absl::StatusOr<std::string> LatestSimilarityJob(Store& store, const std::string& domain_id);

absl::StatusOr<StoredColumn> StoredSimilarityColumn(const pb::JobSpec& spec, const Task& task,
                                                    const GridMap& map, Store& store);

// Sets stored_similarity of the entries the column has (by LibraryEntry::id).
void ApplyStoredColumn(const StoredColumn& column, std::vector<LibraryEntry>& library);

}  // namespace policy_reuse::server

#endif  // POLICY_REUSE_SERVER_SIMILARITY_PRIOR_H_
