// Getting a job, waiting for one to end while showing its progress
// (`watch`), and submitting one with --follow.
#ifndef POLICY_REUSE_CLIENT_FOLLOW_H_
#define POLICY_REUSE_CLIENT_FOLLOW_H_

#include <cstdint>
#include <string>

#include "client/connection.h"
#include "policyreuse/v1/policy_reuse.pb.h"

namespace prclient {

struct FollowOptions {
  int64_t after_sequence = 0;
  // Print every event as one JSON line on stdout instead of the progress
  // display and outcome.
  bool events_json = false;
  int max_reconnects = 8;
};

bool IsTerminal(policyreuse::v1::JobState state);

// Exit code for a job that has ended: 0 SUCCEEDED, 2 otherwise.
int ExitCodeForJob(const policyreuse::v1::Job& job);

// Gets the job that `id_or_name` names (ID or "jobs/ID") into `*job`. Returns
// kExitOk, or the exit code of the failure it has reported on stderr: a
// malformed name or a failed GetJob. `jobs get`, `similarity show` and
// FollowJob.
int FetchJob(Connection& connection, const std::string& id_or_name, policyreuse::v1::Job* job);

// Streams the job that `id_or_name` names (ID or "jobs/ID") until it ends, then
// prints its outcome: the result block in table output, the final Job with
// --output json (no progress then, so stdout stays one JSON document).
// Returns the exit code: ExitCodeForJob, 1 for a malformed name, or
// 10 + code when an RPC fails.
int FollowJob(Connection& connection, const std::string& id_or_name, const FollowOptions& options);

// Submits `spec` (SubmitTask, with `request_id` for retries) and says the
// job's warnings on stderr; then prints the job's name (the Job with
// --output json), or, with `follow`, follows it as FollowJob does. Returns
// the exit code. `submit-task` and `similarity submit`.
int SubmitJob(Connection& connection, policyreuse::v1::JobSpec spec, const std::string& request_id,
              bool follow, int max_reconnects);

}  // namespace prclient

#endif  // POLICY_REUSE_CLIENT_FOLLOW_H_
