#include "server/event_sink.h"

#include <utility>

namespace policy_reuse::server {

absl::Status EventSink::Flush(bool* cancel_requested, const std::string* checkpoint) {
  next_flush_ = absl::Now() + options_.flush_interval;
  if (pending_.empty() && checkpoint == nullptr) return absl::OkStatus();
  job_.set_last_sequence(pending_.last_sequence());
  auto cancel = store_.RecordProgress(job_, lease_, pending_, checkpoint, pending_.last_sequence());
  if (!cancel.ok()) return cancel.status();
  *cancel_requested = *cancel;
  Publish();
  return absl::OkStatus();
}

absl::Status EventSink::Finish(const pb::Policy* policy, const std::string* q_binary) {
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
  if (pending_.empty()) return;
  stored_ = pending_.last_sequence();
  streams_.PublishLater(stream_, std::make_shared<const EventBatch>(std::move(pending_)));
  pending_ = EventBatch(stored_ + 1, options_.batch_events);
}

}  // namespace policy_reuse::server
