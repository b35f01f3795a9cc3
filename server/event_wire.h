// A published batch of events in the form gRPC sends, built once and shared
// by every watcher.
//
// Every event is serialized once, as a JobEvent framed as field 1 of a
// message, into one reference-counted buffer. So a single event is a
// sub-slice of it (a WatchJob message) and a run of events is a sub-slice
// too: a valid WatchJobBatchesResponse, whose only field is `repeated
// JobEvent events = 1`. Handing either to a watcher copies no bytes.
//
// Thread-safety: const methods may be called from any thread; the bytes are
// built by the first caller that needs them (not by the job that published
// the batch, which must not wait for watchers).
#ifndef POLICY_REUSE_SERVER_EVENT_WIRE_H_
#define POLICY_REUSE_SERVER_EVENT_WIRE_H_

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "absl/base/call_once.h"
#include "grpcpp/support/byte_buffer.h"
#include "grpcpp/support/slice.h"
#include "server/event_batch.h"

namespace policy_reuse::server {

class WireChunk {
 public:
  WireChunk(std::string job_name, std::shared_ptr<const EventBatch> batch)
      : job_name_(std::move(job_name)), batch_(std::move(batch)) {}

  int64_t first_sequence() const { return batch_->first_sequence(); }
  int64_t last_sequence() const { return batch_->last_sequence(); }
  const EventBatch& batch() const { return *batch_; }

  // The JobEvent with `sequence` (first..last), serialized.
  grpc::ByteBuffer Event(int64_t sequence) const;
  // The events `from`..`to` (first <= from <= to <= last) as one
  // WatchJobBatchesResponse message.
  grpc::ByteBuffer Events(int64_t from, int64_t to) const;
  // Serialized size of Events(from, to).
  size_t EventsBytes(int64_t from, int64_t to) const;

 private:
  void Build() const;
  size_t Offset(int64_t sequence) const;

  const std::string job_name_;
  const std::shared_ptr<const EventBatch> batch_;
  mutable absl::once_flag built_;
  mutable grpc::Slice bytes_;
  // offsets_[i]: where event first + i starts (its frame); one more at the end.
  mutable std::vector<uint32_t> offsets_;
  // header_[i]: length of event first + i's frame header (tag and length).
  mutable std::vector<uint8_t> header_;
};

}  // namespace policy_reuse::server

#endif  // POLICY_REUSE_SERVER_EVENT_WIRE_H_
