// Small builders shared by the parts of the server that write jobs and
// their events.
#ifndef POLICY_REUSE_SERVER_EVENTS_H_
#define POLICY_REUSE_SERVER_EVENTS_H_

#include "absl/status/status.h"
#include "absl/strings/string_view.h"
#include "absl/time/time.h"
#include "google/protobuf/timestamp.pb.h"
#include "policyreuse/v1/policy_reuse.pb.h"
#include "server/job_lifecycle.h"

namespace policy_reuse::server {

// The current time with sub-second precision (protobuf 3.21's
// TimeUtil::GetCurrentTime has whole seconds only).
google::protobuf::Timestamp Now();

// The time at the resolution of the kernel's tick (CLOCK_REALTIME_COARSE:
// 4 ms on this project's machines, at most 10 ms), read in ~13 ns where
// absl::Now() takes ~70 ns on a KVM guest. A job reads the clock once a
// trial, at a million trials a second; that difference was 7 % of the job.
// It may lag absl::Now() by up to one tick.
absl::Time CoarseNow();

// A state-change event, stamped now; the caller numbers it.
policyreuse::v1::JobEvent StateEvent(policyreuse::v1::JobState state, absl::string_view reason);

// A failed job's Job.error: the code and message of `status` (not OK).
policyreuse::v1::Status ErrorProto(const absl::Status& status);

// Job.error was a string in field 6 before it became a Status in field 13.
// A row stored then parses with that text as an unknown field; this moves it
// into error.message, with code DATA_LOSS when it says so ("DATA_LOSS: ...")
// and UNKNOWN otherwise, so that old failed jobs still say why. Does nothing
// to a job without the old field.
void UpgradeLegacyJobError(policyreuse::v1::Job* job);

}  // namespace policy_reuse::server

#endif  // POLICY_REUSE_SERVER_EVENTS_H_
