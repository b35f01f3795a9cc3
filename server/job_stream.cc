#include "server/job_stream.h"

#include <utility>

namespace policy_reuse::server {

void JobStream::Publish(const std::vector<policyreuse::v1::JobEvent>& events) {
  if (events.empty()) return;
  std::vector<EventPtr> shared;
  shared.reserve(events.size());
  for (const auto& e : events)
    shared.push_back(std::make_shared<const policyreuse::v1::JobEvent>(e));
  absl::MutexLock lock(&mu_);
  for (auto& e : shared) events_.push_back(std::move(e));
  last_ = events.back().sequence();
  while (events_.size() > window_) events_.pop_front();
}

void JobStream::Finish() {
  absl::MutexLock lock(&mu_);
  finished_ = true;
}

int64_t JobStream::last_sequence() const {
  absl::MutexLock lock(&mu_);
  return last_;
}

JobStream::Batch JobStream::Next(int64_t after, size_t max, absl::Duration timeout) {
  absl::MutexLock lock(&mu_);
  const auto ready = [this, after]()
                         ABSL_SHARED_LOCKS_REQUIRED(mu_) { return last_ > after || finished_; };
  mu_.AwaitWithTimeout(absl::Condition(&ready), timeout);
  Batch batch;
  if (after >= last_) {
    batch.finished = finished_;
    return batch;
  }
  const int64_t first_held = events_.empty() ? last_ + 1 : events_.front()->sequence();
  if (after + 1 < first_held) {
    batch.read_store = true;
    return batch;
  }
  for (auto it = events_.begin() + (after + 1 - first_held);
       it != events_.end() && batch.events.size() < max; ++it) {
    batch.events.push_back(*it);
  }
  batch.finished = finished_ && batch.events.empty();
  return batch;
}

std::shared_ptr<JobStream> StreamRegistry::Create(int64_t job_id, int64_t last_sequence) {
  auto stream = std::make_shared<JobStream>(last_sequence);
  absl::MutexLock lock(&mu_);
  streams_[job_id] = stream;
  Touch(job_id);
  return stream;
}

std::shared_ptr<JobStream> StreamRegistry::Find(int64_t job_id) const {
  absl::MutexLock lock(&mu_);
  auto it = streams_.find(job_id);
  return it == streams_.end() ? nullptr : it->second;
}

void StreamRegistry::Remove(int64_t job_id) {
  absl::MutexLock lock(&mu_);
  streams_.erase(job_id);
}

uint64_t StreamRegistry::Generation() const {
  absl::MutexLock lock(&mu_);
  return generation_;
}

void StreamRegistry::Touch(int64_t job_id) {
  if (touched_.size() >= 1024 && touched_.count(job_id) == 0) touched_.clear();
  touched_[job_id] = ++generation_;
  changed_.SignalAll();
}

std::shared_ptr<JobStream> StreamRegistry::WaitFor(int64_t job_id, uint64_t since,
                                                   absl::Duration timeout) {
  const absl::Time deadline = absl::Now() + timeout;
  absl::MutexLock lock(&mu_);
  for (;;) {
    if (auto it = streams_.find(job_id); it != streams_.end()) return it->second;
    if (all_woken_ > since) return nullptr;
    if (auto it = touched_.find(job_id); it != touched_.end() && it->second > since) return nullptr;
    if (changed_.WaitWithDeadline(&mu_, deadline)) {
      // Timed out; the stream may still have appeared just now.
      auto it = streams_.find(job_id);
      return it == streams_.end() ? nullptr : it->second;
    }
  }
}

void StreamRegistry::Wake(int64_t job_id) {
  absl::MutexLock lock(&mu_);
  Touch(job_id);
}

void StreamRegistry::WakeAll() {
  absl::MutexLock lock(&mu_);
  all_woken_ = ++generation_;
  changed_.SignalAll();
}

}  // namespace policy_reuse::server
