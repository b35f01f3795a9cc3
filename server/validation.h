// Checks on requests that need more than a name: job specs, tasks, labels
// and Q tables. Every error is INVALID_ARGUMENT (or NOT_FOUND for a missing
// resource) with the offending field's path in the message.
#ifndef POLICY_REUSE_SERVER_VALIDATION_H_
#define POLICY_REUSE_SERVER_VALIDATION_H_

#include <optional>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "common/grid_map.h"
#include "common/library_decision.h"
#include "common/policy_reuse.h"
#include "common/q_table.h"
#include "common/reuse_method.h"
#include "common/task.h"
#include "policyreuse/v1/policy_reuse.pb.h"
#include "server/store.h"

namespace policy_reuse::server {

// Service-wide caps, so that no request can tie up the server for days or
// exhaust its memory.
inline constexpr int kMaxJobTrials = 1'000'000;
inline constexpr int kMaxJobHorizon = 10'000;
inline constexpr int kMaxJobCandidates = 1000;
inline constexpr int kMaxLabels = 64;

// Defaults of the limits prserver's flags can change (the flags take their
// defaults from here, so there is one source for each).
//
// Goal cells per task (--max_goals). Each goal costs validation, storage in
// every event-free copy of the spec and a line in every list page; no use
// of the paper's tasks needs more than a handful.
inline constexpr int kDefaultMaxGoals = 10'000;
// Estimated peak memory of one job (--max_job_memory_bytes); see
// EstimateJobMemoryBytes().
inline constexpr int64_t kDefaultMaxJobMemoryBytes = int64_t{1} << 30;

// Policies of one similarity matrix (--max_similarity_policies): 64 make
// 4096 entries, 4 million trials with the default 10 runs of 100.
inline constexpr int kDefaultMaxSimilarityPolicies = 64;

struct JobLimits {
  int max_goals = kDefaultMaxGoals;
  int64_t max_job_memory_bytes = kDefaultMaxJobMemoryBytes;
  int max_similarity_policies = kDefaultMaxSimilarityPolicies;
};

// A job's peak memory: every candidate's Q table is held decoded while it
// runs, plus the table being learned and the encoded copies made when the
// result is stored (about four tables more, measured: 40 candidates on a
// 512x512 domain peak at 364 MiB, this says 352 MiB).
int64_t EstimateJobMemoryBytes(int num_candidates, int num_states);

// The task's goals as core cells, checked against `map`: at most
// `max_goals` of them (checked first, before any per-goal work), each in
// bounds, free and listed once, leaving a free cell to start from.
absl::StatusOr<Task> TaskFromProto(absl::string_view field, const pb::Task& task,
                                   const GridMap& map, int max_goals = kDefaultMaxGoals);

// INVALID_ARGUMENT when `task` has more than `max_goals` goals.
absl::Status CheckGoalCount(absl::string_view field, const pb::Task& task, int max_goals);

// Label keys: 1-63 of [a-z0-9_.-]; values at most 255 bytes.
absl::Status ValidateLabels(absl::string_view field,
                            const google::protobuf::Map<std::string, std::string>& labels);

// A policy a spec names: its id and, unless none has that id, the policy.
struct NamedPolicy {
  std::string id;
  std::optional<pb::Policy> policy;
};
// The policies a spec's repeated field `field` names ("policies/{id}" each),
// in order, read together (Store::FindPolicies). INVALID_ARGUMENT naming
// the element for a malformed or repeated name; a store error is prefixed
// with `field`.
absl::StatusOr<std::vector<NamedPolicy>> FindNamedPolicies(
    Store& store, const google::protobuf::RepeatedPtrField<std::string>& names,
    absl::string_view field);

// A Q table from the API with the domain's number of states.
absl::StatusOr<QTable> QTableFromProto(absl::string_view field, const pb::QTable& table,
                                       int expected_states);

// Checks `spec` and returns it with every default filled in: trial counts,
// learning parameters, the seed (drawn at random when unset), the method
// and its options (from the core's MethodConfig), the library rule and
// delta (from LibraryConfig), and the candidates: every policy of the domain
// when none are named, or, when the domain has more than the method's budget
// fits (table2: K_s; bandit: BanditMinSelectionTrials; any: at most
// kMaxJobCandidates), the top m of the prior (library_prior.h), recorded in
// spec.prior; none, with from_scratch set and method SCRATCH, when the
// library has no policy for the domain. Errors name the field
// (INVALID_ARGUMENT for a value out of range or an unknown enum value).
// RESOURCE_EXHAUSTED when the job's estimated memory exceeds
// limits.max_job_memory_bytes.
//
// A spec with `similarity` is a similarity job: NormalizeSimilaritySpec
// (similarity_spec.h) checks it instead. A task spec's
// prior_similarity_job must name a SUCCEEDED similarity job of the same
// domain (similarity_prior.h), whose matrix the prior then ranks by.
absl::StatusOr<pb::JobSpec> NormalizeJobSpec(const pb::JobSpec& spec, Store& store,
                                             const JobLimits& limits = {});

// Fills in the learning parameters (alpha, gamma, horizon, psi, upsilon:
// the paper's values) and checks their ranges, naming the field; draws the
// seed when unset. Shared by task and similarity specs.
absl::Status ResolveLearningAndSeed(pb::JobSpec& spec);

// The core's configuration for a normalized spec: what the job runs, and
// what a spec that NormalizeJobSpec accepted must pass.
PolicyReuseConfig PolicyReuseConfigOf(const pb::JobSpec& spec);
// The same as a ReuseMethod's config (reuse_method.h); kind from spec.method.
MethodConfig MethodConfigOf(const pb::JobSpec& spec);
// The job's library rule (library_decision.h).
LibraryConfig LibraryConfigOf(const pb::JobSpec& spec);

}  // namespace policy_reuse::server

#endif  // POLICY_REUSE_SERVER_VALIDATION_H_
