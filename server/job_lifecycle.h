// The life of a job, in one place: its states, the transitions between them,
// and who may make each.
//
//                     claim                 finish
//   submit ──► QUEUED ──────► RUNNING ───────────────► SUCCEEDED
//                │  ▲           │  │  │                 FAILED
//                │  └───────────┘  │  └─ progress ─┐    CANCELLED
//                │    interrupt    │       (events,│
//                │                 │    checkpoint)│
//                │                 ◄───────────────┘
//                └──── cancel ────► CANCELLED
//   QUEUED or RUNNING ── data loss ──► FAILED
//
// - submit (SubmitTask): a new row, QUEUED, with its first event.
// - claim (a worker): QUEUED -> RUNNING. The worker becomes the job's owner
//   for one run: the row records the owner id and a run generation that
//   every claim increments. The pair is the run's lease.
// - progress (the owner): RUNNING -> RUNNING, appending events and, now and
//   then, a checkpoint.
// - finish (the owner): RUNNING -> SUCCEEDED, FAILED or CANCELLED, with the
//   last events (the terminal state change always last) and, on success, the
//   learned policy, in one transaction.
// - renew (the owner's heartbeat, shared stores): RUNNING -> RUNNING, the
//   lease's expiry moves on; it also tells the owner of a cancel request.
// - release (the owner, stopping without ending the job): RUNNING ->
//   RUNNING, the lease expires now.
// - interrupt (start-up recovery, before any RPC is served; on a shared
//   store, a replica that finds a job's lease expired, just before it
//   claims the job): RUNNING -> QUEUED for jobs whose server stopped or died;
//   they resume from their latest checkpoint.
// - cancel (CancelJob): QUEUED -> CANCELLED at once. For a RUNNING job it
//   sets a cancel request instead, which the owner honours at its next
//   trial; a job whose cancel was requested can no longer end in any other
//   state, so a cancel that CancelJob accepted always ends the job CANCELLED
//   (even one that arrives during the final greedy test). A cancel that comes after
//   the job ended is FAILED_PRECONDITION.
// - cancel interrupted (start-up recovery): a RUNNING job whose cancel was
//   requested before the server stopped ends CANCELLED instead of resuming.
// - data loss (start-up recovery, listing): a row that does not parse ends
//   FAILED with a DATA_LOSS reason, so one corrupt row never stops the
//   server or a list.
// - cancel interrupted also ends a job whose lease expired with its cancel
//   requested, instead of its reclaim.
//
// Every transition is one conditional write (compare-and-set on the current
// state and, for the owner's transitions, on the lease), so a stale runner —
// one whose job was re-queued, claimed again or ended meanwhile — can never
// overwrite it: its write fails with ABORTED and it stops.
//
// Thread safety: everything here is immutable data and pure functions.
#ifndef POLICY_REUSE_SERVER_JOB_LIFECYCLE_H_
#define POLICY_REUSE_SERVER_JOB_LIFECYCLE_H_

#include <cstdint>
#include <initializer_list>
#include <string>

#include "absl/status/status.h"
#include "policyreuse/v1/policy_reuse.pb.h"

namespace policy_reuse::server {

enum class JobTransition {
  kSubmit,
  kClaim,
  kProgress,
  kFinish,
  kInterrupt,
  kCancelQueued,
  kRequestCancel,
  kCancelInterrupted,
  kDataLoss,
  kRenewLease,
  kReleaseLease,
};

enum class JobActor {
  kApi,    // An RPC handler: SubmitTask, CancelJob.
  kOwner,  // The worker holding the run's lease.
  // Start-up, before RPCs are served; a reader meeting a bad row; a replica
  // finding a job's lease expired.
  kRecovery,
};

struct TransitionRule {
  JobTransition transition;
  const char* name;
  std::initializer_list<policyreuse::v1::JobState> from;  // Empty for kSubmit.
  std::initializer_list<policyreuse::v1::JobState> to;
  JobActor actor;
};

// The rule of `transition`, from the one table in job_lifecycle.cc.
const TransitionRule& RuleOf(JobTransition transition);

// OK when `transition` may take a job from `from` to `to`; FAILED_PRECONDITION
// naming the job otherwise.
absl::Status CheckTransition(JobTransition transition, policyreuse::v1::JobState from,
                             policyreuse::v1::JobState to, const std::string& job_name);

// "(1, 2)": the `from` states of `transition`, for a SQL `state IN` guard.
std::string FromStatesSql(JobTransition transition);

bool IsTerminal(policyreuse::v1::JobState state);

// The run that owns a RUNNING job: who claimed it and which claim it was.
struct JobLease {
  std::string owner;
  int64_t generation = 0;
};

}  // namespace policy_reuse::server

#endif  // POLICY_REUSE_SERVER_JOB_LIFECYCLE_H_
