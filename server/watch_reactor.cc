#include "server/watch_reactor.h"

#include <deque>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "absl/base/thread_annotations.h"
#include "absl/strings/str_cat.h"
#include "absl/synchronization/mutex.h"
#include "server/log.h"
#include "server/names.h"
#include "server/thread_priority.h"

namespace policy_reuse::server {
namespace {

// Store rows read per visit to the store (each up to RunnerOptions'
// event_batch events), and live chunks taken from the stream at a time.
constexpr int kStoreRowsPerRead = 8;
constexpr size_t kChunksPerRead = 8;

grpc::Status FromAbsl(const absl::Status& s) {
  return grpc::Status(static_cast<grpc::StatusCode>(s.code()), std::string(s.message()));
}

class Refusal final : public grpc::ServerWriteReactor<grpc::ByteBuffer> {
 public:
  explicit Refusal(grpc::Status status) { Finish(std::move(status)); }
  void OnDone() override { delete this; }
};

class Watch final : public grpc::ServerWriteReactor<grpc::ByteBuffer> {
 public:
  Watch(WatchContext& context, int64_t job_id, int64_t after, WatchForm form,
        const WatchOptions& options, WatcherLimits::Slot slot)
      : context_(context),
        job_id_(job_id),
        form_(form),
        options_(options),
        slot_(std::move(slot)),
        after_(after),
        written_(after) {}

  // Looks the job up on the executor; gRPC's threads never wait on SQLite.
  void Begin() { Post(&Watch::Init); }

  void OnWriteDone(bool ok) override {
    {
      absl::MutexLock lock(&mu_);
      writing_ = false;
      message_.Clear();
      if (ok) {
        written_ = writing_last_;
      } else {
        broken_ = true;
      }
    }
    Pump();
  }

  void OnCancel() override {
    {
      absl::MutexLock lock(&mu_);
      broken_ = true;
    }
    Pump();
  }

  void OnDone() override { Unref(); }

 private:
  // What Pump decided, done once mu_ is released: gRPC's calls may run
  // reactions on this thread, and a dropped waker may release a reference.
  struct Actions {
    bool write = false;
    grpc::WriteOptions write_options;
    bool finish = false;
    grpc::Status status;
    bool read_store = false;
    std::shared_ptr<JobStream> cancel_wait_on;
    uint64_t cancel_wait_token = 0;
  };

  void Ref() { refs_.fetch_add(1, std::memory_order_relaxed); }
  void Unref() {
    if (refs_.fetch_sub(1, std::memory_order_acq_rel) == 1) delete this;
  }

  // Runs `step` on the streaming executor, holding a reference meanwhile.
  void Post(void (Watch::*step)()) {
    Ref();
    context_.executor.Post([this, step] {
      (this->*step)();
      Unref();
    });
  }

  // A waker for the stream: called once at its next change (on the thread
  // that made it), it hands a Pump to the executor. Dropped uncalled, it
  // releases its reference all the same.
  JobStream::Waker MakeWaker() {
    Ref();
    std::shared_ptr<Watch> self(this, [](Watch* w) { w->Unref(); });
    return [self] { self->Post(&Watch::Pump); };
  }

  void Init() {
    auto job = context_.store.GetJob(job_id_);
    std::shared_ptr<JobStream> stream;
    if (job.ok() && !IsTerminal(job->state())) {
      stream = context_.streams.Open(job_id_, job->name(), job->last_sequence());
      // Read again with the stream held: a job that ended in between was
      // ended by someone who could not see this stream, so it will never
      // finish; read the store to the end instead.
      job = context_.store.GetJob(job_id_);
      if (job.ok() && IsTerminal(job->state())) {
        context_.streams.Remove(job_id_, stream.get());
        stream.reset();
      }
    }
    {
      absl::MutexLock lock(&mu_);
      if (!job.ok()) {
        init_error_ = FromAbsl(job.status());
      } else {
        stream_ = std::move(stream);
      }
      ready_ = true;
    }
    Pump();
  }

  void ReadStore() {
    int64_t after = 0;
    bool store_only = false;
    {
      absl::MutexLock lock(&mu_);
      after = after_;
      store_only = stream_ == nullptr;
    }
    auto rows = context_.store.ReadEventBatches(job_id_, after, kStoreRowsPerRead);
    std::vector<std::shared_ptr<const WireChunk>> chunks;
    grpc::Status failed;
    bool done = false;
    std::shared_ptr<JobStream> reopened;
    if (!rows.ok()) {
      failed = FromAbsl(rows.status());
    } else if (!rows->empty()) {
      for (EventBatch& row : *rows) {
        chunks.push_back(std::make_shared<const WireChunk>(
            JobName(job_id_), std::make_shared<const EventBatch>(std::move(row))));
      }
    } else if (store_only) {
      // Everything stored is sent. Done if the job has ended (or is gone);
      // else it is running again (resumed) and has a stream to follow.
      auto job = context_.store.GetJob(job_id_);
      if (!job.ok() || IsTerminal(job->state())) {
        done = true;
      } else {
        reopened = context_.streams.Open(job_id_, job->name(), job->last_sequence());
      }
    } else {
      // The stream said the store holds events after `after`: it never says
      // so before they are committed.
      failed = grpc::Status(grpc::StatusCode::INTERNAL,
                            absl::StrCat("events after ", after, " are missing from the store"));
      LogError(absl::StrCat(JobName(job_id_), ": ", failed.error_message()));
    }
    {
      absl::MutexLock lock(&mu_);
      reading_store_ = false;
      for (auto& c : chunks) pending_.push_back(std::move(c));
      if (!failed.ok()) {
        store_error_ = failed;
      } else if (done) {
        store_done_ = true;
      } else if (reopened != nullptr) {
        stream_ = std::move(reopened);
      }
    }
    Pump();
  }

  // Decides the next step under mu_ and takes it after. Called after every
  // change: start, a write done, a store read done, a stream's wake, cancel.
  void Pump() {
    LowerThisThreadPriority(context_.nice);
    for (;;) {
      Actions act;
      bool again = false;
      {
        absl::MutexLock lock(&mu_);
        if (finished_ || !ready_ || writing_) return;
        again = Decide(act);
      }
      if (act.cancel_wait_on != nullptr) act.cancel_wait_on->CancelWait(act.cancel_wait_token);
      if (act.write) StartWrite(&message_, act.write_options);
      if (act.finish) Finish(std::move(act.status));
      if (act.read_store) Post(&Watch::ReadStore);
      if (!again) return;
    }
  }

  // True when Pump should decide again at once.
  bool Decide(Actions& act) ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_) {
    const auto finish = [&](grpc::Status status) {
      finished_ = true;
      act.finish = true;
      act.status = std::move(status);
      if (wait_token_ != 0) {
        act.cancel_wait_on = stream_;
        act.cancel_wait_token = wait_token_;
        wait_token_ = 0;
      }
      return false;
    };
    if (!init_error_.ok()) return finish(init_error_);
    if (broken_) return finish(grpc::Status(grpc::StatusCode::CANCELLED, "client went away"));
    if (context_.shutting_down.load()) {
      return finish(grpc::Status(
          grpc::StatusCode::UNAVAILABLE,
          absl::StrCat("the server is shutting down; resume with after_sequence=", written_)));
    }
    while (!pending_.empty() && pending_.front()->last_sequence() <= after_) pending_.pop_front();
    if (!pending_.empty()) {
      NextMessage(act);
      return false;
    }
    if (reading_store_) return false;
    if (!store_error_.ok()) return finish(store_error_);
    if (stream_ == nullptr) {
      if (store_done_) return finish(grpc::Status::OK);
      reading_store_ = true;
      act.read_store = true;
      return false;
    }
    JobStream::View view = stream_->Read(after_, kChunksPerRead);
    if (!view.chunks.empty()) {
      for (auto& c : view.chunks) pending_.push_back(std::move(c));
      return true;
    }
    if (view.read_store) {
      reading_store_ = true;
      act.read_store = true;
      return false;
    }
    if (view.finished) {
      // The job ended: whatever it stored without publishing (its end, when
      // it ended outside a run) is in the store.
      stream_.reset();
      return true;
    }
    wait_token_ = stream_->WaitAfter(after_, MakeWaker());
    // Shutdown may have woken the stream's wakers just before this one was
    // left: look again rather than sleep through it.
    return wait_token_ == 0 || context_.shutting_down.load();
  }

  // The next message from pending_.front(), which holds after_ + 1.
  void NextMessage(Actions& act) ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_) {
    const WireChunk& chunk = *pending_.front();
    const int64_t from = after_ + 1;
    int64_t to = from;
    if (form_ == WatchForm::kOneEventPerMessage) {
      message_ = chunk.Event(from);
    } else {
      to = std::min(chunk.last_sequence(), from + options_.max_events_per_message - 1);
      while (to > from && chunk.EventsBytes(from, to) > options_.max_message_bytes) {
        to = from + (to - from) / 2;
      }
      message_ = chunk.Events(from, to);
    }
    after_ = to;
    writing_last_ = to;
    writing_ = true;
    act.write = true;
    // More to send right away: let gRPC coalesce writes; never the first,
    // so the client sees the stream open at once.
    const bool more = to < chunk.last_sequence() || pending_.size() > 1;
    if (more && sent_any_) act.write_options.set_buffer_hint();
    sent_any_ = true;
  }

  WatchContext& context_;
  const int64_t job_id_;
  const WatchForm form_;
  const WatchOptions options_;
  const WatcherLimits::Slot slot_;
  std::atomic<int> refs_{1};  // gRPC's, until OnDone.

  absl::Mutex mu_;
  bool ready_ ABSL_GUARDED_BY(mu_) = false;
  grpc::Status init_error_ ABSL_GUARDED_BY(mu_);
  // Null once the job has ended (or had, when the watch began): the rest
  // is read from the store.
  std::shared_ptr<JobStream> stream_ ABSL_GUARDED_BY(mu_);
  uint64_t wait_token_ ABSL_GUARDED_BY(mu_) = 0;
  // Chunks holding the events after after_, in order.
  std::deque<std::shared_ptr<const WireChunk>> pending_ ABSL_GUARDED_BY(mu_);
  int64_t after_ ABSL_GUARDED_BY(mu_);    // The last event handed to a write.
  int64_t written_ ABSL_GUARDED_BY(mu_);  // The last event whose write completed.
  int64_t writing_last_ ABSL_GUARDED_BY(mu_) = 0;
  grpc::ByteBuffer message_ ABSL_GUARDED_BY(mu_);  // The write in flight.
  bool writing_ ABSL_GUARDED_BY(mu_) = false;
  bool sent_any_ ABSL_GUARDED_BY(mu_) = false;
  bool reading_store_ ABSL_GUARDED_BY(mu_) = false;
  bool store_done_ ABSL_GUARDED_BY(mu_) = false;
  grpc::Status store_error_ ABSL_GUARDED_BY(mu_);
  bool broken_ ABSL_GUARDED_BY(mu_) = false;
  bool finished_ ABSL_GUARDED_BY(mu_) = false;
};

}  // namespace

grpc::ServerWriteReactor<grpc::ByteBuffer>* StartWatch(WatchContext& context, int64_t job_id,
                                                       int64_t after, WatchForm form,
                                                       const WatchOptions& options,
                                                       WatcherLimits::Slot slot) {
  auto* watch = new Watch(context, job_id, after, form, options, std::move(slot));
  watch->Begin();
  return watch;
}

grpc::ServerWriteReactor<grpc::ByteBuffer>* RefuseWatch(grpc::Status status) {
  return new Refusal(std::move(status));
}

}  // namespace policy_reuse::server
