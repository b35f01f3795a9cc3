// The live events of running jobs, shared between the job that produces them
// and the clients that watch it.
//
// A job commits its events to the store in small batches and then publishes
// each batch here, so every event a watcher sees is already durable. The
// stream keeps only a bounded window of recent events; a watcher that has
// fallen behind the window reads the rest back from the store. So a slow
// watcher costs the job nothing and memory stays bounded however long the
// job runs.
#ifndef POLICY_REUSE_SERVER_JOB_STREAM_H_
#define POLICY_REUSE_SERVER_JOB_STREAM_H_

#include <cstdint>
#include <deque>
#include <map>
#include <memory>
#include <vector>

#include "absl/base/thread_annotations.h"
#include "absl/synchronization/mutex.h"
#include "absl/time/time.h"
#include "policyreuse/v1/policy_reuse.pb.h"

namespace policy_reuse::server {

class JobStream {
 public:
  // `last_sequence`: the last event already in the store.
  explicit JobStream(int64_t last_sequence, size_t window = 4096)
      : window_(window), last_(last_sequence) {}

  // Appends committed events, numbered from last_sequence() + 1 on.
  void Publish(const std::vector<policyreuse::v1::JobEvent>& events);
  // No more events will come.
  void Finish();

  // Events are shared, immutable, so handing a batch to a watcher copies
  // pointers only and the job's Publish never waits behind a long copy.
  using EventPtr = std::shared_ptr<const policyreuse::v1::JobEvent>;

  struct Batch {
    std::vector<EventPtr> events;
    bool read_store = false;  // Events after `after` have left the window.
    bool finished = false;    // And none are left to send.
  };
  // Events after `after` (at most `max`), waiting up to `timeout` for one.
  Batch Next(int64_t after, size_t max, absl::Duration timeout);

  int64_t last_sequence() const;

 private:
  const size_t window_;
  mutable absl::Mutex mu_;
  std::deque<EventPtr> events_ ABSL_GUARDED_BY(mu_);
  int64_t last_ ABSL_GUARDED_BY(mu_);
  bool finished_ ABSL_GUARDED_BY(mu_) = false;
};

// The streams of the jobs running now, by job id.
//
// Watchers of a job that has not started yet wait here (WaitFor) instead of
// polling the store: they sleep on a condition variable, costing no CPU,
// until the job's stream is created, someone calls Wake(job_id) (a cancel,
// which ends a queued job without a stream) or WakeAll() (shutdown), or
// their timeout passes.
//
// Thread-safety: every method may be called from any thread.
class StreamRegistry {
 public:
  std::shared_ptr<JobStream> Create(int64_t job_id, int64_t last_sequence);
  // Null when the job is not running: its events are all in the store.
  std::shared_ptr<JobStream> Find(int64_t job_id) const;
  void Remove(int64_t job_id);

  // A counter that every Create, Wake and WakeAll advances. Read it before
  // looking at the store, then pass it to WaitFor: a change in between
  // ends the wait at once, so none is missed.
  uint64_t Generation() const;
  // Waits until the job's stream exists, or the job was created (its
  // stream may already be gone again) or woken after `since`, or WakeAll
  // was called after `since`, or `timeout` passed. Returns the stream if it
  // exists, else null (the caller then re-reads the store).
  std::shared_ptr<JobStream> WaitFor(int64_t job_id, uint64_t since, absl::Duration timeout);
  // Ends the WaitFor calls for `job_id` now.
  void Wake(int64_t job_id);
  // Ends every WaitFor call now.
  void WakeAll();

 private:
  // Records that `job_id` changed, waking its waiters.
  void Touch(int64_t job_id) ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);

  mutable absl::Mutex mu_;
  absl::CondVar changed_;
  uint64_t generation_ ABSL_GUARDED_BY(mu_) = 0;
  // Job -> generation of its latest Create or Wake. Bounded: past 1024
  // jobs the old entries go; a waiter whose entry went merely waits out
  // its timeout.
  std::map<int64_t, uint64_t> touched_ ABSL_GUARDED_BY(mu_);
  uint64_t all_woken_ ABSL_GUARDED_BY(mu_) = 0;
  std::map<int64_t, std::shared_ptr<JobStream>> streams_ ABSL_GUARDED_BY(mu_);
};

}  // namespace policy_reuse::server

#endif  // POLICY_REUSE_SERVER_JOB_STREAM_H_
