// The job queue and the bounded pool of workers that run it.
//
// The queue's truth is the store: a job is QUEUED there from the moment
// SubmitTask returns, and every state change goes through the transitions
// of job_lifecycle.h. Every worker claims the oldest queued job first.
//
// One server (SQLite): Start (to be called before any RPC is served)
// re-queues jobs left RUNNING by a crash or a shutdown ahead of newer ones,
// and the queue is kept here too, so a worker claims a job by its id.
//
// Replicas (a shared store, PostgreSQL; scheduler_replicas.cc): any replica
// may run any job, so workers claim with Store::ClaimNextJob, which also
// takes jobs whose lease expired (their replica died) and resumes them from
// their checkpoint. While the database is out of reach every idle worker's
// claim fails each time it looks; the log says so when that starts, every
// kClaimErrorLogInterval with the count, and when claims work again
// (failure_log.h). Two threads more:
//   - the heartbeat renews the lease of every job running here every
//     HeartbeatInterval(lease). A renewal refused (another replica took the
//     job), or none accepted for a whole lease, marks the run's lease lost:
//     the run stops at its next trial without writing, and says so in the
//     log. A renewal also tells of a cancel request (the fallback for a lost
//     notification).
//   - the change feed follows Store::AwaitJobChanges: a new or re-queued
//     job wakes the idle workers (which also look every HeartbeatInterval
//     for expired leases); a cancel requested on any replica reaches the
//     job running here at once; a job running on another replica advances
//     (and at its end finishes) its stream here, so that watchers here read
//     its events from the store as they are committed. When changes may
//     have been missed (the database restarted), and whenever the feed is
//     idle, it reads the state of every stream it follows from the store.
// A replica that stops releases the leases of the jobs it leaves RUNNING,
// so another replica resumes them at once.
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
#include "server/failure_log.h"
#include "server/job_runner.h"
#include "server/job_stream.h"
#include "server/store.h"

namespace policy_reuse::server {

// How often idle workers that cannot claim (the database down) say so again.
inline constexpr absl::Duration kClaimErrorLogInterval = absl::Seconds(30);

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
  // Shared stores: the lease a claim takes (the store's StoreOptions.lease,
  // the same value), renewed every HeartbeatInterval(lease).
  absl::Duration lease = kDefaultLease;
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
  // A job running here.
  struct Running {
    std::shared_ptr<JobControl> control;
    JobLease lease;      // Empty until claimed.
    absl::Time renewed;  // When the lease was last taken or renewed.
  };

  void WorkerLoop();
  // Shared stores (scheduler_replicas.cc).
  void SharedWorkerLoop();
  void HeartbeatLoop();
  void FeedLoop();
  // What a change of a job means here: wakes workers (`*wake`), tells a
  // local run of its cancel, or moves the job's stream.
  void Apply(const JobChange& change, bool* wake);
  // Reads the state of every stream that a remote run feeds.
  void SweepRemoteStreams();
  // Whether the job runs here under a lease not known to be lost.
  bool RunsHere(int64_t job_id) ABSL_SHARED_LOCKS_REQUIRED(mu_);
  // QUEUED and RUNNING jobs in a shared store, for queue_limit.
  absl::StatusOr<int> ActiveInStore();
  // Waits for a cancelled job running on another replica to end, briefly.
  void AwaitRemoteEnd(int64_t job_id);

  Store& store_;
  StreamRegistry& streams_;
  const SchedulerOptions options_;
  const std::string owner_;
  std::atomic<bool> stop_{false};
  bool stop_flag_ ABSL_GUARDED_BY(mu_) = false;  // stop_, for mu_'s conditions.

  absl::Mutex mu_;
  std::deque<int64_t> queue_ ABSL_GUARDED_BY(mu_);
  std::map<int64_t, Running> running_ ABSL_GUARDED_BY(mu_);
  int reserved_ ABSL_GUARDED_BY(mu_) = 0;  // Submissions being stored.
  // Shared stores: counts the signs that a job may be claimable (a
  // submission here, a change elsewhere); idle workers wait for it to move.
  uint64_t work_signal_ ABSL_GUARDED_BY(mu_) = 0;
  bool workers_done_ ABSL_GUARDED_BY(mu_) = false;  // Stops the heartbeat.
  // The candidates' decoded tables, shared by the workers' jobs.
  PolicyTableCache tables_;
  // Shared stores: the idle workers' failed claims (the database out of
  // reach), logged when they start, every kClaimErrorLogInterval and when
  // they end.
  FailureLog claim_errors_{"claim jobs", kClaimErrorLogInterval};
  std::vector<std::thread> workers_;
  std::thread heartbeat_;
  std::thread feed_;
};

}  // namespace policy_reuse::server

#endif  // POLICY_REUSE_SERVER_SCHEDULER_H_
