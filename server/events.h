// Small builders shared by the parts of the server that write jobs and
// their events.
#ifndef POLICY_REUSE_SERVER_EVENTS_H_
#define POLICY_REUSE_SERVER_EVENTS_H_

#include "absl/strings/string_view.h"
#include "google/protobuf/timestamp.pb.h"
#include "policyreuse/v1/policy_reuse.pb.h"
#include "server/job_lifecycle.h"

namespace policy_reuse::server {

// The current time with sub-second precision (protobuf 3.21's
// TimeUtil::GetCurrentTime has whole seconds only).
google::protobuf::Timestamp Now();

// A state-change event, stamped now; the caller numbers it.
policyreuse::v1::JobEvent StateEvent(policyreuse::v1::JobState state, absl::string_view reason);

}  // namespace policy_reuse::server

#endif  // POLICY_REUSE_SERVER_EVENTS_H_
