// Serialized forms of a policy's Q table.
//
// Binary (for storage and the wire), little-endian:
//   "PRQT"  u32 version (=1)  u32 num_states  u32 num_actions (=4)
//   f64[num_states * num_actions] values, row-major by state
//   u32 CRC-32 of all preceding bytes
// JSON (for people and scripts):
//   {"format": "policy-reuse/q-table", "version": 1, "num_states": S,
//    "num_actions": 4, "q": [[q_N, q_E, q_S, q_W], ...],
//    "greedy": "NESW..."}   // one letter per state; ignored when decoding
// Both round-trip exactly: decoding an encoding gives an equal table. Decoding
// rejects anything malformed, truncated, oversized or non-finite with a
// message that says what is wrong.
#ifndef POLICY_REUSE_COMMON_POLICY_CODEC_H_
#define POLICY_REUSE_COMMON_POLICY_CODEC_H_

#include <cstdint>
#include <string>

#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "common/q_table.h"

namespace policy_reuse {

inline constexpr uint32_t kPolicyFormatVersion = 1;
// Largest table accepted on decode: a 1024x1024 map.
inline constexpr int kMaxPolicyStates = 1024 * 1024;

std::string EncodeQTableBinary(const QTable& q);
absl::StatusOr<QTable> DecodeQTableBinary(absl::string_view bytes);

std::string EncodeQTableJson(const QTable& q);
absl::StatusOr<QTable> DecodeQTableJson(absl::string_view json);

// CRC-32 (IEEE 802.3, as zlib) of `bytes`.
uint32_t Crc32(absl::string_view bytes);

// A policy's checksum (the API's Policy.checksum): the CRC-32 of its binary
// encoding without the 4-byte trailer, which is also the value that trailer
// holds. A client recomputes it from exported BINARY bytes as
// zlib.crc32(data[:-4]) (or reads data[-4:] as a little-endian u32). Tables
// that differ in any value have different checksums but for CRC collisions.
// 0 for input shorter than a trailer.
uint32_t QTableChecksum(absl::string_view binary);
// The checksum `binary` carries in its trailer: for bytes EncodeQTableBinary
// wrote (or that DecodeQTableBinary accepted), QTableChecksum's value, read
// without a pass over the table. 0 for input shorter than a trailer.
uint32_t QTableChecksumTrailer(absl::string_view binary);

}  // namespace policy_reuse

#endif  // POLICY_REUSE_COMMON_POLICY_CODEC_H_
