// Runs one job of the Policy Reuse algorithm from its stored spec to an end,
// publishing its events live and storing them in batches.
//
// A job's events are a deterministic function of its spec (the seed
// included): a job resumed after a restart re-runs from the start and skips
// the events already stored, so watchers see one gapless sequence and the
// learned policy is the one an uninterrupted run would have learned.
#ifndef POLICY_REUSE_SERVER_JOB_RUNNER_H_
#define POLICY_REUSE_SERVER_JOB_RUNNER_H_

#include <atomic>
#include <cstdint>

#include "server/job_stream.h"
#include "server/store.h"

namespace policy_reuse::server {

struct JobControl {
  std::atomic<bool> cancel{false};          // CancelJob: end as CANCELLED.
  const std::atomic<bool>* stop = nullptr;  // Server shutdown: leave RUNNING, resume later.
};

// Greedy trials run on a finished policy to measure its gain.
inline constexpr int kPolicyTestTrials = 1000;

// Runs job `job_id` (state QUEUED or RUNNING in the store).
void RunJob(Store& store, StreamRegistry& streams, int64_t job_id, JobControl& control);

}  // namespace policy_reuse::server

#endif  // POLICY_REUSE_SERVER_JOB_RUNNER_H_
