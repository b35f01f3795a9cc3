// The live events of jobs that have not ended, shared between the job that
// produces them and the clients that watch it.
//
// A job commits its events to the store in batches and then publishes each
// batch here, so every event a watcher sees is already durable. The stream
// keeps only a bounded window of recent batches; a watcher that has fallen
// behind the window reads the rest back from the store. So a slow watcher
// costs the job nothing and memory stays bounded however long the job runs.
//
// Watchers do not poll and hold no thread while they wait: a watcher with
// nothing to send leaves a waker (WaitAfter), which the next change calls
// once. Wakers run on the thread that made the change (often the job's), so
// they must only hand work elsewhere (see watch_reactor.h).
//
// Thread-safety: every method may be called from any thread.
#ifndef POLICY_REUSE_SERVER_JOB_STREAM_H_
#define POLICY_REUSE_SERVER_JOB_STREAM_H_

#include <cstdint>
#include <deque>
#include <functional>
#include <map>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "absl/base/thread_annotations.h"
#include "absl/synchronization/mutex.h"
#include "server/event_batch.h"
#include "server/event_wire.h"

namespace policy_reuse::server {

// Events a stream keeps for watchers that are nearly caught up, by default.
inline constexpr int64_t kDefaultStreamWindowEvents = 1 << 16;

class JobStream {
 public:
  // `stored_last`: the last event already in the store.
  JobStream(std::string job_name, int64_t stored_last,
            int64_t window_events = kDefaultStreamWindowEvents)
      : job_name_(std::move(job_name)), window_events_(window_events), base_(stored_last) {}

  const std::string& job_name() const { return job_name_; }

  // --- The producer: the job's runner, or whoever ends a job ---

  // Appends a committed batch; it must follow the events published so far.
  void Publish(std::shared_ptr<const EventBatch> batch);
  // Events up to `stored_last` are in the store, also those written without
  // being published (the claim's RUNNING event, a cancel's end).
  void Advance(int64_t stored_last);
  // The job has ended and its events, up to `stored_last`, are all stored.
  void Finish(int64_t stored_last);
  // Calls every waker, for a change outside the stream (shutdown).
  void WakeAll();

  // --- Watchers ---

  struct View {
    // Chunks holding the events after `after`, in order (the first may
    // begin before after + 1).
    std::vector<std::shared_ptr<const WireChunk>> chunks;
    // The next events are not in the window: read them from the store.
    bool read_store = false;
    // None will come: the job ended and `after` is its last event.
    bool finished = false;
  };
  // What there is after `after`: at most `max_chunks` chunks.
  View Read(int64_t after, size_t max_chunks) const;

  using Waker = std::function<void()>;
  // When Read(after) would give nothing (no chunks, nothing to read from the
  // store, not finished), keeps `wake` to be called once at the next change
  // and returns a token for CancelWait; otherwise returns 0 and drops it.
  uint64_t WaitAfter(int64_t after, Waker wake);
  // Drops a waker that has not been called yet.
  void CancelWait(uint64_t token);

  int64_t last_sequence() const;

 private:
  // Takes the wakers, to call them outside the lock.
  std::vector<Waker> TakeWakers() ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  int64_t LastLocked() const ABSL_SHARED_LOCKS_REQUIRED(mu_);

  const std::string job_name_;
  const int64_t window_events_;
  mutable absl::Mutex mu_;
  std::deque<std::shared_ptr<const WireChunk>> window_ ABSL_GUARDED_BY(mu_);
  int64_t window_size_ ABSL_GUARDED_BY(mu_) = 0;  // Events in window_.
  int64_t base_ ABSL_GUARDED_BY(mu_);             // Events up to it are stored.
  bool finished_ ABSL_GUARDED_BY(mu_) = false;
  uint64_t next_token_ ABSL_GUARDED_BY(mu_) = 1;
  std::map<uint64_t, Waker> wakers_ ABSL_GUARDED_BY(mu_);
};

// The streams of the jobs that have not ended, by job id.
//
// A stream exists while its job runs, and also while anyone watches a job
// that is queued: its watchers wait on it, costing nothing, until the job
// starts or ends. Whoever ends a job Finishes and Removes its stream. On a
// database shared by replicas, a job may run on another replica: the
// scheduler's change feed (scheduler.h) then Advances and Finishes its
// stream here, and its watchers read its events from the store.
//
// A job hands its batches over with PublishLater and FinishLater, which
// only queue them: a thread of the registry's own publishes them in order.
// So the job never waits on a lock that a watcher holds; the threads that
// serve watchers run at a lower priority (thread_priority.h), and a job
// that waited on one of them would run at their pace.
//
// Thread-safety: every method may be called from any thread.
class StreamRegistry {
 public:
  StreamRegistry();
  ~StreamRegistry();  // Publishes what is queued, then stops its thread.
  StreamRegistry(const StreamRegistry&) = delete;
  StreamRegistry& operator=(const StreamRegistry&) = delete;

  // stream->Publish(batch), soon, in the order of these calls.
  void PublishLater(std::shared_ptr<JobStream> stream, std::shared_ptr<const EventBatch> batch);
  // stream->Finish(stored_last), after what was queued before it.
  void FinishLater(std::shared_ptr<JobStream> stream, int64_t stored_last);

  // The job's stream, created if there is none. `stored_last` (the job's
  // last stored event) is used only when creating it.
  std::shared_ptr<JobStream> Open(int64_t job_id, const std::string& job_name, int64_t stored_last);
  // Null when there is none.
  std::shared_ptr<JobStream> Find(int64_t job_id) const;
  // The ids of the jobs that have a stream, in order.
  std::vector<int64_t> JobIds() const;
  // Forgets the job's stream if it is `stream`.
  void Remove(int64_t job_id, const JobStream* stream);
  // Finishes and forgets the job's stream, if any: the job ended outside a
  // run (a queued job cancelled) with its last event `stored_last`.
  void Finish(int64_t job_id, int64_t stored_last);
  // Calls every waker of every stream (shutdown).
  void WakeAll();

 private:
  struct Delivery {
    std::shared_ptr<JobStream> stream;
    std::shared_ptr<const EventBatch> batch;  // Null: Finish(stored_last).
    int64_t stored_last = 0;
  };
  void Deliver(Delivery delivery);
  void DeliveryLoop();

  mutable absl::Mutex mu_;
  std::map<int64_t, std::shared_ptr<JobStream>> streams_ ABSL_GUARDED_BY(mu_);

  // Shared by the jobs and the delivery thread only, never by a watcher.
  absl::Mutex delivery_mu_;
  std::deque<Delivery> deliveries_ ABSL_GUARDED_BY(delivery_mu_);
  bool stopping_ ABSL_GUARDED_BY(delivery_mu_) = false;
  std::thread delivery_thread_;
};

}  // namespace policy_reuse::server

#endif  // POLICY_REUSE_SERVER_JOB_STREAM_H_
