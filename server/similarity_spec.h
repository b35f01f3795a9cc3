// The spec of a similarity-matrix job (JobSpec.similarity): its checks and
// defaults, and the core's configuration it runs with.
//
// Errors are INVALID_ARGUMENT naming the field, with a bounded echo of the
// value (quote.h): an unknown, repeated or malformed policy name, a policy
// of another domain, more policies than limits.max_similarity_policies (or,
// with none named, a domain holding more), none at all, trials or runs out
// of range, more than kMaxSimilarityTrials trials in all, and any field a
// similarity job does not read. RESOURCE_EXHAUSTED when the job's estimated
// memory exceeds limits.max_job_memory_bytes.
//
// Thread safety: pure functions of their arguments and the store's state.
#ifndef POLICY_REUSE_SERVER_SIMILARITY_SPEC_H_
#define POLICY_REUSE_SERVER_SIMILARITY_SPEC_H_

#include <cstdint>

#include "absl/status/statusor.h"
#include "common/grid_map.h"
#include "common/similarity_matrix.h"
#include "policyreuse/v1/policy_reuse.pb.h"
#include "server/store.h"
#include "server/validation.h"

namespace policy_reuse::server {

// Bounds of SimilarityOptions, and of a job's trials in all (n * n * runs *
// trials): 10 million trials of pi-reuse take about a minute on one core.
inline constexpr int kMaxSimilarityTrialsPerRun = 100'000;
inline constexpr int kMaxSimilarityRuns = 1000;
inline constexpr int64_t kMaxSimilarityTrials = 10'000'000;

// Returns `spec` (with similarity set, on `map`, the parsed map of its
// domain) with every default filled in: the policies (every policy of the
// domain, in id order, when none are named), trials and runs, the learning
// parameters and the seed, and skip_library (a similarity job learns no
// policy, so none is reserved for it).
absl::StatusOr<pb::JobSpec> NormalizeSimilaritySpec(pb::JobSpec spec, Store& store,
                                                    const GridMap& map, const JobLimits& limits);

// The core's configuration for a normalized similarity spec, on one thread
// (a job runs on one worker; the matrix is the same on any number).
SimilarityMatrixConfig SimilarityConfigOf(const pb::JobSpec& spec);

// n * n * runs * trials of a normalized spec: its JobProgress.trials_total.
int64_t SimilarityTrials(const pb::JobSpec& spec);

}  // namespace policy_reuse::server

#endif  // POLICY_REUSE_SERVER_SIMILARITY_SPEC_H_
