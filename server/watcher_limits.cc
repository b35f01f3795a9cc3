#include "server/watcher_limits.h"

#include "absl/strings/str_cat.h"

namespace policy_reuse::server {

WatcherLimits::Slot::~Slot() {
  if (limits_ != nullptr) limits_->Release(job_id_);
}

WatcherLimits::Slot& WatcherLimits::Slot::operator=(Slot&& other) noexcept {
  if (this != &other) {
    if (limits_ != nullptr) limits_->Release(job_id_);
    limits_ = other.limits_;
    job_id_ = other.job_id_;
    other.limits_ = nullptr;
  }
  return *this;
}

absl::Status WatcherLimits::Acquire(int64_t job_id, Slot* slot) {
  absl::MutexLock lock(&mu_);
  if (open_ >= total_) {
    return absl::ResourceExhaustedError(absl::StrCat(
        "the server has ", open_, " open watches, its limit (prserver --max_watchers=", total_,
        "); retry later"));
  }
  int& for_job = per_job_open_[job_id];
  if (for_job >= per_job_) {
    return absl::ResourceExhaustedError(
        absl::StrCat("jobs/", job_id, " has ", for_job,
                     " open watches, the limit per job (prserver --max_watchers_per_job=", per_job_,
                     "); retry later"));
  }
  ++for_job;
  ++open_;
  *slot = Slot(this, job_id);
  return absl::OkStatus();
}

void WatcherLimits::Release(int64_t job_id) {
  absl::MutexLock lock(&mu_);
  --open_;
  auto it = per_job_open_.find(job_id);
  if (it != per_job_open_.end() && --it->second == 0) per_job_open_.erase(it);
}

}  // namespace policy_reuse::server
