// Assembling ImportPolicy's client stream: the first message's metadata and
// the Q table's bytes from every message's `data`, under a total limit, then
// the decoded table. The service keeps the RPC handler to reading the
// stream and storing the result; the rules of the stream live here.
#ifndef POLICY_REUSE_SERVER_POLICY_UPLOAD_H_
#define POLICY_REUSE_SERVER_POLICY_UPLOAD_H_

#include <atomic>
#include <cstdint>
#include <string>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "common/q_table.h"
#include "policyreuse/v1/policy_reuse.pb.h"

namespace policy_reuse::server {

namespace pb = ::policyreuse::v1;

// Default of --max_import_bytes, the most `data` one ImportPolicy may send
// in all: twice the binary table of the largest domain (1024x1024 states x 4
// actions x 8 bytes = 32 MiB), so that the largest table imports in BINARY
// with room to spare, while a stream can never make the server buffer more
// than this (plus one message).
inline constexpr int64_t kDefaultMaxImportBytes = int64_t{64} << 20;

// Default of --max_concurrent_imports: ImportPolicy streams open at once.
// Each may buffer up to --max_import_bytes and then decode it, so this bounds
// the memory imports can take (4 x 64 MiB x about 2.5 by default).
inline constexpr int kDefaultMaxConcurrentImports = 4;

// A place among the `limit` imports that may run at once, held for the
// life of the object. ok() is false when all were taken (then it holds
// none).
class UploadSlot {
 public:
  UploadSlot(std::atomic<int>& open, int limit) : open_(open) {
    ok_ = open_.fetch_add(1) < limit;
    if (!ok_) open_.fetch_sub(1);
  }
  ~UploadSlot() {
    if (ok_) open_.fetch_sub(1);
  }
  UploadSlot(const UploadSlot&) = delete;
  UploadSlot& operator=(const UploadSlot&) = delete;

  bool ok() const { return ok_; }

 private:
  std::atomic<int>& open_;
  bool ok_;
};

class PolicyUpload {
 public:
  // `max_data_bytes`: the most `data`, summed over the stream (> 0).
  explicit PolicyUpload(int64_t max_data_bytes) : max_data_bytes_(max_data_bytes) {}

  // Takes the next message of the stream (its `data` is moved out).
  // INVALID_ARGUMENT when the first one has no `policy` or its format is
  // not an ExportFormat, or a later one carries metadata (policy_id,
  // policy, format) or no data (so a stream has at most max_data_bytes + 1
  // messages); RESOURCE_EXHAUSTED, naming --max_import_bytes, when the data
  // so far passes max_data_bytes.
  absl::Status Add(pb::ImportPolicyRequest& message);

  // After the last message. INVALID_ARGUMENT when there was none, or when
  // the table came both inline (policy.q_table) and as `data`.
  absl::Status Finish() const;

  // Valid after Finish() succeeded.
  const std::string& policy_id() const { return first_.policy_id(); }
  const pb::Policy& policy() const { return first_.policy(); }

  // The table, decoded from `data` (or taken from policy.q_table) and
  // checked to have `expected_states` states and finite values:
  // INVALID_ARGUMENT naming the field otherwise. Call once; it releases the
  // buffered bytes.
  absl::StatusOr<QTable> TakeTable(int expected_states);

 private:
  const int64_t max_data_bytes_;
  int64_t messages_ = 0;
  pb::ImportPolicyRequest first_;  // Without its data.
  std::string data_;
};

}  // namespace policy_reuse::server

#endif  // POLICY_REUSE_SERVER_POLICY_UPLOAD_H_
