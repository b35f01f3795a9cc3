// Writing the experiment's output files.
#ifndef POLICY_REUSE_EXPERIMENT_FILE_UTIL_H_
#define POLICY_REUSE_EXPERIMENT_FILE_UTIL_H_

#include <string>

#include "absl/status/status.h"
#include "absl/strings/string_view.h"

namespace policy_reuse {

// Creates `dir` (and its parents) if needed and checks that a file can be
// written in it, so that a bad --out fails before minutes of computing
// rather than after.
absl::Status PrepareOutputDirectory(const std::string& dir);

// Replaces the file at `path` with `contents`. Errors name the path.
absl::Status WriteTextFile(const std::string& path, absl::string_view contents);

}  // namespace policy_reuse

#endif  // POLICY_REUSE_EXPERIMENT_FILE_UTIL_H_
