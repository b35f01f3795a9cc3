#include "server/event_wire.h"

#include <utility>

#include "google/protobuf/io/coded_stream.h"

namespace policy_reuse::server {

namespace {
void DeleteString(void* s) { delete static_cast<std::string*>(s); }
}  // namespace

void WireChunk::Build() const {
  absl::call_once(built_, [this] {
    auto* out = new std::string;
    out->reserve(static_cast<size_t>(batch_->size()) * 80);
    offsets_.reserve(static_cast<size_t>(batch_->size()) + 1);
    header_.reserve(static_cast<size_t>(batch_->size()));
    batch_->ForEachAfter(
        job_name_, batch_->first_sequence() - 1, [&](const policyreuse::v1::JobEvent& e) {
          const size_t size = e.ByteSizeLong();
          offsets_.push_back(static_cast<uint32_t>(out->size()));
          uint8_t header[1 + 10];
          header[0] = 0x0a;  // Field 1, length-delimited.
          uint8_t* end = google::protobuf::io::CodedOutputStream::WriteVarint32ToArray(
              static_cast<uint32_t>(size), header + 1);
          header_.push_back(static_cast<uint8_t>(end - header));
          out->append(reinterpret_cast<const char*>(header), end - header);
          const size_t at = out->size();
          out->resize(at + size);
          e.SerializeWithCachedSizesToArray(reinterpret_cast<uint8_t*>(out->data() + at));
        });
    offsets_.push_back(static_cast<uint32_t>(out->size()));
    bytes_ = grpc::Slice(out->data(), out->size(), &DeleteString, out);
  });
}

size_t WireChunk::Offset(int64_t sequence) const {
  return offsets_[static_cast<size_t>(sequence - batch_->first_sequence())];
}

grpc::ByteBuffer WireChunk::Event(int64_t sequence) const {
  Build();
  const size_t i = static_cast<size_t>(sequence - batch_->first_sequence());
  grpc::Slice slice = bytes_.sub(offsets_[i] + header_[i], offsets_[i + 1]);
  return grpc::ByteBuffer(&slice, 1);
}

grpc::ByteBuffer WireChunk::Events(int64_t from, int64_t to) const {
  Build();
  grpc::Slice slice = bytes_.sub(Offset(from), Offset(to + 1));
  return grpc::ByteBuffer(&slice, 1);
}

size_t WireChunk::EventsBytes(int64_t from, int64_t to) const {
  Build();
  return Offset(to + 1) - Offset(from);
}

}  // namespace policy_reuse::server
