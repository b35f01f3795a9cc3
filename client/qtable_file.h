// Reading a Q table file for `policies import`, checked here first so that
// a bad file gets a local error naming it.
//
// The two forms `policies export` writes are accepted, told apart by their
// first non-blank byte ('{' is JSON): the versioned "PRQT" binary and the
// JSON document, both specified in common/policy_codec.h. The decoding is the
// core's own codec (the small pr_codec library), so a file that imports is
// exactly one the server could have written.
#ifndef POLICY_REUSE_CLIENT_QTABLE_FILE_H_
#define POLICY_REUSE_CLIENT_QTABLE_FILE_H_

#include <cstdint>
#include <string>

#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "common/policy_codec.h"
#include "policyreuse/v1/policy_reuse.pb.h"

namespace prclient {

// Either form, detected from the content.
absl::StatusOr<policyreuse::v1::QTable> DecodeQTableFile(absl::string_view bytes);

// Either form, decoded and encoded again as the binary form, which is what
// `policies import` streams: the smallest (a 1024x1024 domain's table is 32
// MiB, its JSON about three times that, over the server's default
// --max_import_bytes).
absl::StatusOr<std::string> QTableFileToBinary(absl::string_view bytes);

using policy_reuse::Crc32;

}  // namespace prclient

#endif  // POLICY_REUSE_CLIENT_QTABLE_FILE_H_
