// What a job reads from the store before it runs: its domain's map and its
// policies' Q tables, decoded.
//
// Errors name what they are about: the store's own (NOT_FOUND for a domain
// or policy deleted since the job was submitted, ...), prefixed with the
// policy's name; DATA_LOSS when the stored bytes do not decode.
#ifndef POLICY_REUSE_SERVER_STORED_INPUTS_H_
#define POLICY_REUSE_SERVER_STORED_INPUTS_H_

#include <memory>
#include <string>

#include "absl/status/statusor.h"
#include "common/grid_map.h"
#include "common/q_table.h"
#include "policyreuse/v1/policy_reuse.pb.h"
#include "server/policy_table_cache.h"
#include "server/store.h"

namespace policy_reuse::server {

// The map of `spec.domain`.
absl::StatusOr<GridMap> LoadDomainMap(Store& store, const policyreuse::v1::JobSpec& spec);

// The Q table of the policy named `name` ("policies/{id}") as stored now:
// the one in `cache` when it holds this version of the policy (same
// checksum and creation time), else read, checked, decoded and cached.
// `what` says what the policy is to the job in messages ("candidate",
// "policy"). `meta`, when the caller has read the policy already, saves
// reading it again.
absl::StatusOr<std::shared_ptr<const QTable>> LoadPolicyTable(
    Store& store, PolicyTableCache& cache, const std::string& name, const std::string& what,
    const policyreuse::v1::Policy* meta = nullptr);

}  // namespace policy_reuse::server

#endif  // POLICY_REUSE_SERVER_STORED_INPUTS_H_
