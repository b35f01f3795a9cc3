// Reading a Q table file for `policies import`, so the request carries plain
// values and the server never has to trust a file format from the client.
//
// Two forms are accepted, told apart by their first byte ('{' is JSON):
//   binary, little-endian: "PRQT" u32 version(=1) u32 num_states
//     u32 num_actions(=4) f64[num_states * 4] u32 CRC-32 of all before it
//   JSON: {"format": "policy-reuse/q-table", "version": 1, "num_states": S,
//     "num_actions": 4, "q": [[n, e, s, w], ...]}  (other keys are ignored)
// These are the forms `policies export` writes. The decoder is written
// here rather than shared with the server so that the client depends only on
// the public API; it is as strict as the server's, so that a file that
// imports is one the server would also have written.
#ifndef POLICY_REUSE_CLIENT_QTABLE_FILE_H_
#define POLICY_REUSE_CLIENT_QTABLE_FILE_H_

#include <cstdint>
#include <string>

#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "policyreuse/v1/policy_reuse.pb.h"

namespace prclient {

inline constexpr int kNumActions = 4;
// Same bound as the server: a 1024 x 1024 map.
inline constexpr int kMaxStates = 1024 * 1024;

// Either form, detected from the content.
absl::StatusOr<policyreuse::v1::QTable> DecodeQTableFile(absl::string_view bytes);

absl::StatusOr<policyreuse::v1::QTable> DecodeQTableBinary(absl::string_view bytes);
absl::StatusOr<policyreuse::v1::QTable> DecodeQTableJson(absl::string_view text);

// CRC-32 (IEEE 802.3, as zlib's crc32()).
uint32_t Crc32(absl::string_view bytes);

}  // namespace prclient

#endif  // POLICY_REUSE_CLIENT_QTABLE_FILE_H_
