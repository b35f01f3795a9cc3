// The job queue and the bounded pool of workers that run it.
//
// The queue's truth is the store: a job is QUEUED there from the moment
// SubmitTask returns. On start-up, jobs left RUNNING by a crash or a shutdown
// go back to the queue (their restart count goes up) ahead of newer ones, and
// every worker resumes the oldest queued job first.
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
};

class Scheduler {
 public:
  Scheduler(Store& store, StreamRegistry& streams, SchedulerOptions options)
      : store_(store), streams_(streams), options_(options) {}
  ~Scheduler() { Shutdown(); }

  // Re-queues interrupted jobs, loads the queue and starts the workers.
  absl::Status Start();

  // Stores a QUEUED job for a normalized spec and queues it. With a used
  // request_id, returns that earlier job instead.
  absl::StatusOr<pb::Job> Submit(const pb::JobSpec& spec, const std::string& request_id);

  // Cancels a queued job at once, or a running one at its next trial
  // (waiting briefly for it to end). FAILED_PRECONDITION for a finished job.
  absl::StatusOr<pb::Job> Cancel(int64_t job_id);

  // Running jobs stop at their next trial and stay RUNNING in the store, to
  // be resumed by the next Start. Idempotent.
  void Shutdown();

 private:
  void WorkerLoop();

  Store& store_;
  StreamRegistry& streams_;
  const SchedulerOptions options_;
  std::atomic<bool> stop_{false};

  absl::Mutex mu_;
  std::deque<int64_t> queue_ ABSL_GUARDED_BY(mu_);
  std::map<int64_t, std::shared_ptr<JobControl>> running_ ABSL_GUARDED_BY(mu_);
  int reserved_ ABSL_GUARDED_BY(mu_) = 0;  // Submissions being stored.
  std::vector<std::thread> workers_;
};

}  // namespace policy_reuse::server

#endif  // POLICY_REUSE_SERVER_SCHEDULER_H_
