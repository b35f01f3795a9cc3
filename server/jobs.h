// The jobs as the API defines them: submitting a task, reading, listing,
// cancelling and deleting jobs, and checking a watch request.
//
// Each method takes its RPC's request message and returns the response
// message, or a status whose message names the field at fault:
// INVALID_ARGUMENT for a malformed request (a bad spec is refused before
// anything is stored), NOT_FOUND / FAILED_PRECONDITION as the store and the
// lifecycle decide (job_lifecycle.h), RESOURCE_EXHAUSTED past a limit (the
// queue, a job's memory). The RPC handlers only map that status
// (service.cc). Running the jobs is the scheduler's (scheduler.h).
//
// Thread safety: every method may be called concurrently.
#ifndef POLICY_REUSE_SERVER_JOBS_H_
#define POLICY_REUSE_SERVER_JOBS_H_

#include <cstdint>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "policyreuse/v1/policy_reuse.pb.h"
#include "server/paging.h"
#include "server/scheduler.h"
#include "server/store.h"
#include "server/validation.h"

namespace policy_reuse::server {

struct JobsOptions {
  JobLimits limits;
  // The server's --max_message_bytes; list pages stay below it.
  int max_message_bytes = kDefaultMaxMessageBytes;
};

// What a WatchJob or WatchJobBatches request asks for, checked.
struct WatchTarget {
  int64_t job_id = 0;
  int64_t after_sequence = 0;
};

class Jobs {
 public:
  // Neither is owned; both must outlive this.
  Jobs(Store& store, Scheduler& scheduler, JobsOptions options)
      : store_(store), scheduler_(scheduler), options_(options) {}

  // Normalizes the spec against today's library and queues the job. A retry
  // (same request_id, same spec) gets the job its first try made, even when
  // today's library or queue would refuse it; the same request_id with
  // another spec is INVALID_ARGUMENT.
  absl::StatusOr<pb::Job> SubmitTask(const pb::SubmitTaskRequest& request);
  absl::StatusOr<pb::Job> GetJob(const pb::GetJobRequest& request);
  // The matrix of a similarity job (its result's similarity_matrix):
  // FAILED_PRECONDITION when the job is not a similarity job or has not
  // SUCCEEDED (saying which state it is in).
  absl::StatusOr<pb::SimilarityMatrix> GetSimilarityMatrix(const pb::GetJobRequest& request);
  absl::StatusOr<pb::ListJobsResponse> ListJobs(const pb::ListJobsRequest& request);
  absl::StatusOr<pb::Job> CancelJob(const pb::CancelJobRequest& request);
  absl::Status DeleteJob(const pb::DeleteJobRequest& request);

  // The job and resume point of a watch request (either form); the job need
  // not exist yet to be named (the watch then ends NOT_FOUND).
  template <typename WatchRequest>
  static absl::StatusOr<WatchTarget> ResolveWatch(const WatchRequest& request) {
    return ResolveWatch(request.name(), request.after_sequence());
  }

 private:
  static absl::StatusOr<WatchTarget> ResolveWatch(const std::string& name, int64_t after_sequence);

  Store& store_;
  Scheduler& scheduler_;
  const JobsOptions options_;
};

}  // namespace policy_reuse::server

#endif  // POLICY_REUSE_SERVER_JOBS_H_
