// The one place a library policy's message is built: by ImportPolicy for an
// uploaded table, by a job for the table it learned, and in the FULL view of
// GetPolicy.
#ifndef POLICY_REUSE_SERVER_POLICY_MESSAGE_H_
#define POLICY_REUSE_SERVER_POLICY_MESSAGE_H_

#include <string>

#include "absl/strings/string_view.h"
#include "common/q_table.h"
#include "policyreuse/v1/policy_reuse.pb.h"

namespace policy_reuse::server {

namespace pb = ::policyreuse::v1;

// What a policy says about itself, whoever made it. Fields are copied.
struct PolicyDescription {
  std::string policy_id;  // Valid (names.h); the message's name is policies/{policy_id}.
  std::string domain;     // domains/{id}
  pb::Task task;
  std::string display_name;
  google::protobuf::Map<std::string, std::string> labels;
};

// The description of an uploaded policy (the first ImportPolicy message's
// metadata) under `policy_id`.
PolicyDescription DescribeImport(const std::string& policy_id, const pb::Policy& uploaded);
// The description of the policy a job learns (its normalized spec).
PolicyDescription DescribeLearned(const pb::JobSpec& spec);

// The BASIC view of a new policy: the description, the gain its greedy test
// measured, the table's size, the checksum of `q_binary` (its PRQT encoding,
// what the store keeps) and the creation time (now).
pb::Policy NewPolicyMessage(const PolicyDescription& description, const QTable& q,
                            absl::string_view q_binary, double measured_gain);

// Where a learned policy came from: the job, its seed and its parameters.
pb::Provenance ProvenanceOf(const pb::Job& job);

// Adds the FULL view's fields: the Q table and its greedy action per state.
void FillFullView(const QTable& q, pb::Policy* policy);

}  // namespace policy_reuse::server

#endif  // POLICY_REUSE_SERVER_POLICY_MESSAGE_H_
