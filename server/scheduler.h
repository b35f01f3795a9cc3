// The job queue and the bounded pool of workers that run it.
//
// The queue's truth is the store: a job is QUEUED there from the moment
// SubmitTask returns, and every state change goes through the transitions
// of job_lifecycle.h. Start (to be called before any RPC is served)
// re-queues jobs left RUNNING by a crash or a shutdown ahead of newer ones;
// every worker claims the oldest queued job first.
//
// Thread safety: all methods may be called from any thread.
#ifndef POLICY_REUSE_SERVER_SCHEDULER_H_
#define POLICY_REUSE_SERVER_SCHEDULER_H_

#include <atomic>
#include <cstdint>
#include <deque>
#include <map>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "absl/base/thread_annotations.h"
#include "absl/status/statusor.h"
#include "absl/synchronization/mutex.h"
#include "server/job_runner.h"
#include "server/job_stream.h"
#include "server/store.h"

namespace policy_reuse::server {

struct SchedulerOptions {
  int workers = 2;
  // Most jobs queued or running at once; SubmitTask beyond it is
  // RESOURCE_EXHAUSTED.
  int queue_limit = 1000;
  // The workers' nice value (thread_priority.h): jobs are batch work, so the
  // threads that answer calls (nice 0) come first on a busy machine, and a
  // SubmitTask does not wait behind the jobs it queued. 0 runs them like the
  // rest.
  int worker_nice = 5;
  RunnerOptions runner;
};

class Scheduler {
 public:
  Scheduler(Store& store, StreamRegistry& streams, SchedulerOptions options);
  ~Scheduler() { Shutdown(); }

  // Re-queues interrupted jobs, loads the queue and starts the workers.
  absl::Status Start();

  // Stores a QUEUED job for a normalized spec and queues it. A used
  // request_id returns that earlier job instead (see Store::InsertJob).
  // `warnings` go on the job and into its first event.
  absl::StatusOr<pb::Job> Submit(const pb::JobSpec& spec, const std::string& request_id,
                                 const std::string& request_fingerprint,
                                 const std::vector<std::string>& warnings = {});

  // Cancels a queued job at once, or a running one at its next trial
  // (waiting briefly for it to end); an accepted cancel always ends the job
  // CANCELLED. FAILED_PRECONDITION for a job that has ended.
  absl::StatusOr<pb::Job> Cancel(int64_t job_id);

  // Running jobs checkpoint, stop at their next trial and stay RUNNING in
  // the store, to be resumed by the next Start. Idempotent.
  void Shutdown();

  // This process's owner id in job leases.
  const std::string& owner() const { return owner_; }

 private:
  void WorkerLoop();

  Store& store_;
  StreamRegistry& streams_;
  const SchedulerOptions options_;
  const std::string owner_;
  std::atomic<bool> stop_{false};
  bool stop_flag_ ABSL_GUARDED_BY(mu_) = false;  // stop_, for mu_'s conditions.

  absl::Mutex mu_;
  std::deque<int64_t> queue_ ABSL_GUARDED_BY(mu_);
  std::map<int64_t, std::shared_ptr<JobControl>> running_ ABSL_GUARDED_BY(mu_);
  int reserved_ ABSL_GUARDED_BY(mu_) = 0;  // Submissions being stored.
  std::vector<std::thread> workers_;
};

}  // namespace policy_reuse::server

#endif  // POLICY_REUSE_SERVER_SCHEDULER_H_
