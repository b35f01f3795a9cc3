#include "server/failure_log.h"

#include "absl/strings/str_cat.h"

namespace policy_reuse::server {

std::optional<std::string> FailureLog::Failed(const absl::Status& error, absl::Time now) {
  absl::MutexLock lock(&mu_);
  ++failures_;
  if (failures_ == 1) {
    first_ = logged_ = now;
    unlogged_ = 0;
    return absl::StrCat("cannot ", what_, ": ", error.ToString(), "; trying again (logged every ",
                        absl::FormatDuration(every_), " until it works)");
  }
  ++unlogged_;
  if (now - logged_ < every_) return std::nullopt;
  std::string line = absl::StrCat(
      "still cannot ", what_, " (", unlogged_, " more failures in ",
      absl::FormatDuration(absl::Trunc(now - logged_, absl::Seconds(1))), "; failing for ",
      absl::FormatDuration(absl::Trunc(now - first_, absl::Seconds(1))), "): ", error.ToString());
  logged_ = now;
  unlogged_ = 0;
  return line;
}

std::optional<std::string> FailureLog::Succeeded(absl::Time now) {
  absl::MutexLock lock(&mu_);
  if (failures_ == 0) return std::nullopt;
  std::string line = absl::StrCat(
      "can ", what_, " again, after ", failures_, failures_ == 1 ? " failure" : " failures", " in ",
      absl::FormatDuration(absl::Trunc(now - first_, absl::Milliseconds(100))));
  failures_ = 0;
  unlogged_ = 0;
  return line;
}

}  // namespace policy_reuse::server
