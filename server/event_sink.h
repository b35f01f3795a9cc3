// Where a running job's events go: numbered, stored in batches, published.
#ifndef POLICY_REUSE_SERVER_EVENT_SINK_H_
#define POLICY_REUSE_SERVER_EVENT_SINK_H_

#include <algorithm>
#include <cstdint>
#include <deque>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "absl/base/thread_annotations.h"
#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/synchronization/mutex.h"
#include "absl/time/clock.h"
#include "absl/time/time.h"
#include "policyreuse/v1/policy_reuse.pb.h"
#include "server/event_batch.h"
#include "server/events.h"
#include "server/job_lifecycle.h"
#include "server/job_stream.h"
#include "server/store.h"

namespace policy_reuse::server {

struct EventSinkOptions {
  // Events are committed (and published) in batches of this many, or this
  // often: a row of the store per batch (event_batch.h).
  int64_t batch_events = 4096;
  absl::Duration flush_interval = absl::Milliseconds(50);
  // Batches that FlushBehind may leave to the sink's writer thread before it
  // waits for the store; 0 makes FlushBehind write at once, as Flush does.
  int max_batches_behind = 2;
  // FlushBehind writes at once when the job's thread was preempted since
  // the last one (no core to spare for the writer). Tests turn it off to
  // exercise the writer whatever the machine's load.
  bool write_inline_when_preempted = true;
};

// Numbers a run's events, stores them in batches under the run's lease and
// publishes each batch to the job's watchers once it is committed.
//
// A resumed run regenerates the events its previous runs stored (the run is
// deterministic); the sink drops those by number, so watchers and the store
// see every event once. The job's terminal events come last whatever the
// run had caught up with (EmitFinal).
//
// A job's periodic batches are written behind it (FlushBehind): a thread of
// the sink's own commits them in order while the job runs on, so that a
// job with a free core never waits on the store. (The thread is started by
// the job's, so it runs at the job's nice value.) Every other write (Flush,
// Finish) first waits for those, so the store always receives a run's
// events in order and without gaps, and a batch is published only once it
// is committed.
//
// Errors are the store's: ABORTED when the lease went stale (another run
// owns the job; nothing more may be written), others when the write failed
// (nothing of it was stored or published; the caller may retry: the batches
// not written are kept, and the next Flush or Finish writes them first).
//
// Not thread-safe: one job thread owns it (the writer thread is internal).
// `store`, `streams` and `job` are not owned and must outlive it.
class EventSink {
 public:
  EventSink(Store& store, StreamRegistry& streams, std::shared_ptr<JobStream> stream, pb::Job& job,
            JobLease lease, int64_t next, int64_t stored, const EventSinkOptions& options)
      : store_(store),
        streams_(streams),
        stream_(std::move(stream)),
        job_(job),
        lease_(std::move(lease)),
        stored_(stored),
        next_(next),
        options_(options),
        pending_(stored + 1, options.batch_events) {}
  // Waits for the write under way, if any, and drops the batches not yet
  // written: a run that leaves without Flush or Finish (its lease lost, the
  // database out of reach) is resumed from its checkpoint by another, which
  // regenerates them.
  ~EventSink();
  EventSink(const EventSink&) = delete;
  EventSink& operator=(const EventSink&) = delete;

  // Numbers an event of the deterministic run and stamps it now. One whose
  // number is already stored (a resumed job regenerating what it had
  // written) is dropped.
  void Emit(pb::JobEvent event) {
    if (next_++ <= stored_) return;
    *event.mutable_time() = Stamp(Now());
    pending_.Append(std::move(event));
  }
  // The same for a trial, stamped with its `time_micros` (read from the
  // coarse clock, which may lag the events' own by a tick).
  void EmitTrial(EventBatch::Trial trial) {
    if (next_++ <= stored_) return;
    trial.time_micros = std::max(trial.time_micros, floor_micros_);
    floor_micros_ = trial.time_micros;
    pending_.AppendTrial(trial);
  }

  // Numbers an event of the job's end: after every stored and pending one,
  // so the terminal event is always the last, even in a run cancelled before
  // it caught up with its stored events.
  // (Its number is its place: the batch numbers what it appends.)
  void EmitFinal(pb::JobEvent event) {
    *event.mutable_time() = Stamp(Now());
    final_.push_back(std::move(event));
  }
  void DropFinal() { final_.clear(); }

  // False while the run is regenerating events that are already stored.
  bool caught_up() const { return next_ > stored_; }
  int64_t last_emitted() const { return next_ - 1; }

  // Whether enough events have gathered, or, as of `now`, enough time has
  // passed, to store them.
  bool FlushDue(absl::Time now) const {
    return pending_.size() >= options_.batch_events || now >= next_flush_;
  }

  // Stores the job row and the pending events (with `checkpoint`, covering
  // them all, when given) in one transaction, then publishes the events;
  // first, in order, the batches left behind (see FlushBehind), each
  // published once stored even if a later write fails. While catching up
  // there is nothing new to store. Sets *cancel_requested when the store
  // (this write or one behind) saw a cancel requested.
  absl::Status Flush(bool* cancel_requested, const std::string* checkpoint = nullptr);

  // Flush without the checkpoint, left to the writer thread: returns at
  // once unless max_batches_behind batches are still to be written. (A job
  // thread that was preempted since the last call writes the batch itself,
  // as Flush does: there is no core to spare for the writer.) Errors
  // and cancels are those of the writes behind it so far: after a failed
  // one, every call returns its error, keeping the events pending, until
  // Flush or Finish writes what it left.
  absl::Status FlushBehind(bool* cancel_requested);

  // Stores the job's end: the pending and final events with the job row in
  // its terminal state and, when given, the learned policy, after the
  // batches left behind (as Flush). Nothing of the end is published or kept
  // when it fails.
  absl::Status Finish(const pb::Policy* policy, const std::string* q_binary);

 private:
  // A batch and the job row to store with it.
  struct Write {
    pb::Job job;
    std::shared_ptr<const EventBatch> events;
  };
  // Whether the job's thread was preempted since the last call: then the
  // machine has no core to spare, and a writer thread would only share the
  // job's core with it (the scheduler puts a thread it wakes beside its
  // waker when no core is idle), so the job writes its batch itself.
  bool NoCoreToSpare();
  // The pending events as a batch; they count as stored.
  std::shared_ptr<const EventBatch> TakeBatch();
  // The same with the job row, as a Write.
  Write TakePending();
  // Stores `write` and, once it is committed, publishes its events.
  // Returns whether a cancel was requested.
  absl::StatusOr<bool> StoreAndPublish(const Write& write);
  // Waits for the writer thread, then writes what it left, in order.
  absl::Status WriteBehindNow(bool* cancel_requested);
  void WriterLoop();
  void Publish();
  // `t`, or the latest time stamped when that is later: event times never
  // go backwards within a run, whichever clock they come from.
  google::protobuf::Timestamp Stamp(google::protobuf::Timestamp t);

  Store& store_;
  StreamRegistry& streams_;
  const std::shared_ptr<JobStream> stream_;
  pb::Job& job_;
  const JobLease lease_;
  int64_t stored_;  // Last sequence in the store, or handed to the writer.
  int64_t next_;    // Of the next deterministic event.
  const EventSinkOptions options_;
  EventBatch pending_;  // Events stored_ + 1 ...

  // Batches handed to the writer thread; the job's thread reads and writes
  // stored_ and pending_ only, and the writer thread behind_ and what follows.
  absl::Mutex mu_;
  std::deque<Write> behind_ ABSL_GUARDED_BY(mu_);  // Not yet written, in order.
  bool writing_ ABSL_GUARDED_BY(mu_) = false;      // The front one is being written.
  absl::Status failed_ ABSL_GUARDED_BY(mu_);       // Stops the writer until WriteBehindNow.
  bool cancel_seen_ ABSL_GUARDED_BY(mu_) = false;  // By any write; it stays.
  bool stopping_ ABSL_GUARDED_BY(mu_) = false;
  std::thread writer_;              // Started by the first FlushBehind.
  long involuntary_switches_ = -1;  // The job thread's, at the last FlushBehind.
  std::vector<pb::JobEvent> final_;
  absl::Time next_flush_ = absl::Now() + options_.flush_interval;
  int64_t floor_micros_ = absl::ToUnixMicros(absl::Now());  // No event is stamped earlier.
};

}  // namespace policy_reuse::server

#endif  // POLICY_REUSE_SERVER_EVENT_SINK_H_
