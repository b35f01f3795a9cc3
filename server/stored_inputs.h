// What a job reads from the store before it runs: its domain's map and its
// policies' Q tables, decoded.
//
// Errors name what they are about: the store's own (NOT_FOUND for a domain
// or policy deleted since the job was submitted, ...), prefixed with the
// policy's name (or, when reading them all fails, with what they are);
// DATA_LOSS when the stored bytes do not decode.
#ifndef POLICY_REUSE_SERVER_STORED_INPUTS_H_
#define POLICY_REUSE_SERVER_STORED_INPUTS_H_

#include <memory>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "common/grid_map.h"
#include "common/q_table.h"
#include "policyreuse/v1/policy_reuse.pb.h"
#include "server/policy_table_cache.h"
#include "server/store.h"

namespace policy_reuse::server {

// The map of `spec.domain`.
absl::StatusOr<GridMap> LoadDomainMap(Store& store, const policyreuse::v1::JobSpec& spec);

// A policy of a job and its Q table as stored now.
struct StoredPolicy {
  policyreuse::v1::Policy meta;
  std::shared_ptr<const QTable> table;
};

// The policies named `names` ("policies/{id}"), in that order: their
// metadata read together (Store::FindPolicies), and each Q table the one
// in `cache` when it holds this version of the policy (same checksum and
// creation time), else read, checked, decoded and cached. `what` says what
// the policies are to the job in messages ("candidate", "policy"). A
// malformed or repeated name is INVALID_ARGUMENT (FindNamedPolicies).
absl::StatusOr<std::vector<StoredPolicy>> LoadPolicies(
    Store& store, PolicyTableCache& cache,
    const google::protobuf::RepeatedPtrField<std::string>& names, const std::string& what);

// The Q table of the one policy `name`, as LoadPolicies loads it.
absl::StatusOr<std::shared_ptr<const QTable>> LoadPolicyTable(Store& store, PolicyTableCache& cache,
                                                              const std::string& name,
                                                              const std::string& what);

}  // namespace policy_reuse::server

#endif  // POLICY_REUSE_SERVER_STORED_INPUTS_H_
