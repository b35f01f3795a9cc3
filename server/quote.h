// Quoting a client's value in an error message, bounded.
//
// A status message travels in the response's trailing metadata, which
// clients cap (gRPC's default is 8 KiB): echoing a 10,000-character id in
// full would replace the useful error with "received initial metadata size
// exceeds limit". Every error that repeats a value from the request goes
// through Quote().
#ifndef POLICY_REUSE_SERVER_QUOTE_H_
#define POLICY_REUSE_SERVER_QUOTE_H_

#include <cstddef>
#include <string>

#include "absl/strings/string_view.h"

namespace policy_reuse::server {

// Longest prefix of a value that an error message repeats.
inline constexpr size_t kMaxQuotedBytes = 64;

// `value` in single quotes, bytes outside printable ASCII hex-escaped; a
// longer value is cut to its first kMaxQuotedBytes bytes and followed by
// "... (N bytes)".
std::string Quote(absl::string_view value);

}  // namespace policy_reuse::server

#endif  // POLICY_REUSE_SERVER_QUOTE_H_
