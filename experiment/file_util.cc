#include "experiment/file_util.h"

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <system_error>

#include "absl/strings/str_cat.h"

namespace policy_reuse {

absl::Status PrepareOutputDirectory(const std::string& dir) {
  std::error_code error;
  std::filesystem::create_directories(dir, error);
  if (error) {
    return absl::PermissionDeniedError(
        absl::StrCat("cannot create output folder '", dir, "': ", error.message()));
  }
  if (!std::filesystem::is_directory(dir, error)) {
    return absl::FailedPreconditionError(absl::StrCat("output path '", dir, "' is not a folder"));
  }
  const std::string probe = (std::filesystem::path(dir) / ".prexperiment-probe").string();
  if (absl::Status s = WriteTextFile(probe, ""); !s.ok()) {
    return absl::PermissionDeniedError(
        absl::StrCat("output folder '", dir, "' is not writable: ", s.message()));
  }
  std::filesystem::remove(probe, error);
  return absl::OkStatus();
}

absl::Status WriteTextFile(const std::string& path, absl::string_view contents) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  if (!out) {
    return absl::PermissionDeniedError(
        absl::StrCat("cannot open '", path, "' for writing: ", std::strerror(errno)));
  }
  out.write(contents.data(), static_cast<std::streamsize>(contents.size()));
  out.close();
  if (!out) return absl::DataLossError(absl::StrCat("error while writing '", path, "'"));
  return absl::OkStatus();
}

}  // namespace policy_reuse
