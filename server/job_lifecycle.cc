#include "server/job_lifecycle.h"

#include <algorithm>
#include <iterator>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"

namespace policy_reuse::server {
namespace {

namespace pb = ::policyreuse::v1;

// The lifecycle, as data. Order follows JobTransition.
const TransitionRule kRules[] = {
    {JobTransition::kSubmit, "submit", {}, {pb::JOB_STATE_QUEUED}, JobActor::kApi},
    {JobTransition::kClaim,
     "claim",
     {pb::JOB_STATE_QUEUED},
     {pb::JOB_STATE_RUNNING},
     JobActor::kOwner},
    {JobTransition::kProgress,
     "progress",
     {pb::JOB_STATE_RUNNING},
     {pb::JOB_STATE_RUNNING},
     JobActor::kOwner},
    {JobTransition::kFinish,
     "finish",
     {pb::JOB_STATE_RUNNING},
     {pb::JOB_STATE_SUCCEEDED, pb::JOB_STATE_FAILED, pb::JOB_STATE_CANCELLED},
     JobActor::kOwner},
    {JobTransition::kInterrupt,
     "interrupt",
     {pb::JOB_STATE_RUNNING},
     {pb::JOB_STATE_QUEUED},
     JobActor::kRecovery},
    {JobTransition::kCancelQueued,
     "cancel",
     {pb::JOB_STATE_QUEUED},
     {pb::JOB_STATE_CANCELLED},
     JobActor::kApi},
    {JobTransition::kRequestCancel,
     "request cancel",
     {pb::JOB_STATE_RUNNING},
     {pb::JOB_STATE_RUNNING},
     JobActor::kApi},
    {JobTransition::kCancelInterrupted,
     "cancel interrupted",
     {pb::JOB_STATE_RUNNING},
     {pb::JOB_STATE_CANCELLED},
     JobActor::kRecovery},
    {JobTransition::kDataLoss,
     "data loss",
     {pb::JOB_STATE_QUEUED, pb::JOB_STATE_RUNNING},
     {pb::JOB_STATE_FAILED},
     JobActor::kRecovery},
    {JobTransition::kRenewLease,
     "renew the lease",
     {pb::JOB_STATE_RUNNING},
     {pb::JOB_STATE_RUNNING},
     JobActor::kOwner},
    {JobTransition::kReleaseLease,
     "release the lease",
     {pb::JOB_STATE_RUNNING},
     {pb::JOB_STATE_RUNNING},
     JobActor::kOwner},
};

bool Contains(std::initializer_list<pb::JobState> states, pb::JobState s) {
  return std::find(states.begin(), states.end(), s) != states.end();
}

}  // namespace

const TransitionRule& RuleOf(JobTransition transition) {
  static_assert(std::size(kRules) == static_cast<size_t>(JobTransition::kReleaseLease) + 1);
  return kRules[static_cast<size_t>(transition)];
}

absl::Status CheckTransition(JobTransition transition, pb::JobState from, pb::JobState to,
                             const std::string& job_name) {
  const TransitionRule& rule = RuleOf(transition);
  if (Contains(rule.from, from) && Contains(rule.to, to)) return absl::OkStatus();
  return absl::FailedPreconditionError(absl::StrCat(job_name, " is ", pb::JobState_Name(from),
                                                    "; it cannot ", rule.name, " to ",
                                                    pb::JobState_Name(to)));
}

std::string FromStatesSql(JobTransition transition) {
  const TransitionRule& rule = RuleOf(transition);
  return absl::StrCat("(",
                      absl::StrJoin(rule.from, ", ",
                                    [](std::string* out, pb::JobState s) {
                                      absl::StrAppend(out, static_cast<int>(s));
                                    }),
                      ")");
}

bool IsTerminal(pb::JobState state) {
  return state == pb::JOB_STATE_SUCCEEDED || state == pb::JOB_STATE_FAILED ||
         state == pb::JOB_STATE_CANCELLED;
}

}  // namespace policy_reuse::server
