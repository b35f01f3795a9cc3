// Checks on requests that need more than a name: job specs, tasks, labels
// and Q tables. Every error is INVALID_ARGUMENT (or NOT_FOUND for a missing
// resource) with the offending field's path in the message.
#ifndef POLICY_REUSE_SERVER_VALIDATION_H_
#define POLICY_REUSE_SERVER_VALIDATION_H_

#include <string>

#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "common/grid_map.h"
#include "common/q_table.h"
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

// The task's goals as core cells, checked against `map`.
absl::StatusOr<Task> TaskFromProto(absl::string_view field, const pb::Task& task,
                                   const GridMap& map);

// Label keys: 1-63 of [a-z0-9_.-]; values at most 255 bytes.
absl::Status ValidateLabels(absl::string_view field,
                            const google::protobuf::Map<std::string, std::string>& labels);

// A Q table from the API with the domain's number of states.
absl::StatusOr<QTable> QTableFromProto(absl::string_view field, const pb::QTable& table,
                                       int expected_states);

// Checks `spec` and returns it with every default filled in: trial counts,
// learning parameters, the seed (drawn at random when unset), and the
// candidates (every policy of the domain when none are named; none, with
// from_scratch set, when the library has no policy for the domain).
absl::StatusOr<pb::JobSpec> NormalizeJobSpec(const pb::JobSpec& spec, Store& store);

}  // namespace policy_reuse::server

#endif  // POLICY_REUSE_SERVER_VALIDATION_H_
