// Reading and writing the local files some commands take ("-" is stdin or
// stdout).
#ifndef POLICY_REUSE_CLIENT_FILES_H_
#define POLICY_REUSE_CLIENT_FILES_H_

#include <string>

#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"

namespace prclient {

absl::StatusOr<std::string> ReadFileOrStdin(const std::string& path);

// Writes through a temporary file in the same directory and renames it, so
// a failed or interrupted export never leaves a truncated file at `path`.
absl::Status WriteFileOrStdout(const std::string& path, absl::string_view data);

}  // namespace prclient

#endif  // POLICY_REUSE_CLIENT_FILES_H_
