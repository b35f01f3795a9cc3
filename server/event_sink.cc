#include "server/event_sink.h"

#include <sys/resource.h>

#include <system_error>
#include <utility>

namespace policy_reuse::server {

EventSink::~EventSink() {
  {
    absl::MutexLock lock(&mu_);
    stopping_ = true;
  }
  if (writer_.joinable()) writer_.join();
}

absl::Status EventSink::Flush(bool* cancel_requested, const std::string* checkpoint) {
  next_flush_ = absl::Now() + options_.flush_interval;
  bool cancel_behind = false;
  absl::Status behind = WriteBehindNow(&cancel_behind);
  *cancel_requested = cancel_behind;
  if (!behind.ok()) return behind;
  if (pending_.empty() && checkpoint == nullptr) return absl::OkStatus();
  job_.set_last_sequence(pending_.last_sequence());
  auto cancel = store_.RecordProgress(job_, lease_, pending_, checkpoint, pending_.last_sequence());
  if (!cancel.ok()) return cancel.status();
  if (*cancel) {
    absl::MutexLock lock(&mu_);
    cancel_seen_ = true;  // Which FlushBehind goes on reporting.
  }
  *cancel_requested = cancel_behind || *cancel;
  Publish();
  return absl::OkStatus();
}

absl::Status EventSink::FlushBehind(bool* cancel_requested) {
  {
    absl::MutexLock lock(&mu_);
    *cancel_requested = cancel_seen_;
    // After a failure the events stay pending, for Flush or Finish.
    if (!failed_.ok()) return failed_;
  }
  if (options_.max_batches_behind <= 0 ||
      (options_.write_inline_when_preempted && NoCoreToSpare())) {
    return Flush(cancel_requested);
  }
  next_flush_ = absl::Now() + options_.flush_interval;
  if (pending_.empty()) return absl::OkStatus();
  if (!writer_.joinable()) {
    try {
      writer_ = std::thread(&EventSink::WriterLoop, this);
    } catch (const std::system_error&) {
      return Flush(cancel_requested);  // No thread to be had: write at once.
    }
  }
  absl::MutexLock lock(&mu_);
  const auto room = [this]() ABSL_SHARED_LOCKS_REQUIRED(mu_) {
    return static_cast<int>(behind_.size()) < options_.max_batches_behind || !failed_.ok();
  };
  mu_.Await(absl::Condition(&room));
  *cancel_requested = cancel_seen_;
  if (!failed_.ok()) return failed_;
  behind_.push_back(TakePending());
  return absl::OkStatus();
}

absl::Status EventSink::Finish(const pb::Policy* policy, const std::string* q_binary) {
  // A cancel the writes behind saw is FinishJob's to answer (CANCELLED).
  bool cancel_behind = false;
  if (absl::Status s = WriteBehindNow(&cancel_behind); !s.ok()) return s;
  EventBatch events = pending_;
  for (const pb::JobEvent& e : final_) events.Append(e);
  job_.set_last_sequence(events.last_sequence());
  absl::Status s = store_.FinishJob(job_, lease_, events, policy, q_binary);
  if (s.ok()) {
    pending_ = std::move(events);
    Publish();
    final_.clear();
  }
  return s;
}

bool EventSink::NoCoreToSpare() {
  rusage usage{};
  if (getrusage(RUSAGE_THREAD, &usage) != 0) return false;
  const bool preempted = usage.ru_nivcsw > involuntary_switches_ && involuntary_switches_ >= 0;
  involuntary_switches_ = usage.ru_nivcsw;
  return preempted;
}

std::shared_ptr<const EventBatch> EventSink::TakeBatch() {
  stored_ = pending_.last_sequence();
  auto batch = std::make_shared<const EventBatch>(std::move(pending_));
  pending_ = EventBatch(stored_ + 1, options_.batch_events);
  return batch;
}

EventSink::Write EventSink::TakePending() {
  job_.set_last_sequence(pending_.last_sequence());
  return Write{job_, TakeBatch()};
}

absl::StatusOr<bool> EventSink::StoreAndPublish(const Write& write) {
  auto cancel = store_.RecordProgress(write.job, lease_, *write.events);
  if (cancel.ok()) streams_.PublishLater(stream_, write.events);
  return cancel;
}

absl::Status EventSink::WriteBehindNow(bool* cancel_requested) {
  std::deque<Write> left;
  {
    absl::MutexLock lock(&mu_);
    const auto settled = [this]() ABSL_SHARED_LOCKS_REQUIRED(mu_) {
      return !writing_ && (behind_.empty() || !failed_.ok());
    };
    mu_.Await(absl::Condition(&settled));
    *cancel_requested = cancel_seen_;
    if (behind_.empty()) return absl::OkStatus();
    left.swap(behind_);
  }
  // The writer is stopped by its failure: write what it left, in order.
  for (; !left.empty(); left.pop_front()) {
    auto cancel = StoreAndPublish(left.front());
    if (!cancel.ok()) {
      absl::MutexLock lock(&mu_);
      behind_.swap(left);
      failed_ = cancel.status();
      return failed_;
    }
    if (*cancel) {
      *cancel_requested = true;
      absl::MutexLock lock(&mu_);
      cancel_seen_ = true;
    }
  }
  absl::MutexLock lock(&mu_);
  failed_ = absl::OkStatus();
  return absl::OkStatus();
}

void EventSink::WriterLoop() {
  for (;;) {
    const Write* write = nullptr;
    {
      absl::MutexLock lock(&mu_);
      const auto ready = [this]() ABSL_SHARED_LOCKS_REQUIRED(mu_) {
        return (!behind_.empty() && failed_.ok()) || stopping_;
      };
      mu_.Await(absl::Condition(&ready));
      // Stopping drops what is left (see ~EventSink).
      if (stopping_ || !failed_.ok()) return;
      writing_ = true;
      // Stays at the front (no one else takes from behind_ while writing_).
      write = &behind_.front();
    }
    auto cancel = StoreAndPublish(*write);
    absl::MutexLock lock(&mu_);
    writing_ = false;
    if (cancel.ok()) {
      cancel_seen_ = cancel_seen_ || *cancel;
      behind_.pop_front();
    } else {
      failed_ = cancel.status();
    }
  }
}

google::protobuf::Timestamp EventSink::Stamp(google::protobuf::Timestamp t) {
  const int64_t micros = t.seconds() * 1'000'000 + t.nanos() / 1'000;
  if (micros >= floor_micros_) {
    floor_micros_ = micros;
    return t;
  }
  t.set_seconds(floor_micros_ / 1'000'000);
  t.set_nanos(static_cast<int32_t>(floor_micros_ % 1'000'000) * 1'000);
  return t;
}

void EventSink::Publish() {
  if (!pending_.empty()) streams_.PublishLater(stream_, TakeBatch());
}

}  // namespace policy_reuse::server
