#include "server/job_stream.h"

#include <algorithm>
#include <utility>

namespace policy_reuse::server {

int64_t JobStream::LastLocked() const {
  return window_.empty() ? base_ : std::max(base_, window_.back()->last_sequence());
}

std::vector<JobStream::Waker> JobStream::TakeWakers() {
  std::vector<Waker> wakers;
  wakers.reserve(wakers_.size());
  for (auto& [token, wake] : wakers_) wakers.push_back(std::move(wake));
  wakers_.clear();
  return wakers;
}

void JobStream::Publish(std::shared_ptr<const EventBatch> batch) {
  if (batch->empty()) return;
  auto chunk = std::make_shared<const WireChunk>(job_name_, std::move(batch));
  std::vector<Waker> wakers;
  {
    absl::MutexLock lock(&mu_);
    window_size_ += chunk->last_sequence() - chunk->first_sequence() + 1;
    window_.push_back(std::move(chunk));
    while (window_.size() > 1 && window_size_ > window_events_) {
      window_size_ -= window_.front()->last_sequence() - window_.front()->first_sequence() + 1;
      window_.pop_front();
    }
    wakers = TakeWakers();
  }
  for (Waker& wake : wakers) wake();
}

void JobStream::Advance(int64_t stored_last) {
  std::vector<Waker> wakers;
  {
    absl::MutexLock lock(&mu_);
    if (stored_last <= base_) return;
    base_ = stored_last;
    wakers = TakeWakers();
  }
  for (Waker& wake : wakers) wake();
}

void JobStream::Finish(int64_t stored_last) {
  std::vector<Waker> wakers;
  {
    absl::MutexLock lock(&mu_);
    base_ = std::max(base_, stored_last);
    finished_ = true;
    wakers = TakeWakers();
  }
  for (Waker& wake : wakers) wake();
}

void JobStream::WakeAll() {
  std::vector<Waker> wakers;
  {
    absl::MutexLock lock(&mu_);
    wakers = TakeWakers();
  }
  for (Waker& wake : wakers) wake();
}

int64_t JobStream::last_sequence() const {
  absl::MutexLock lock(&mu_);
  return LastLocked();
}

JobStream::View JobStream::Read(int64_t after, size_t max_chunks) const {
  absl::MutexLock lock(&mu_);
  View view;
  if (after >= LastLocked()) {
    view.finished = finished_;
    return view;
  }
  // The window, when it holds after + 1; else the store has it.
  if (window_.empty() || after + 1 < window_.front()->first_sequence() ||
      after >= window_.back()->last_sequence()) {
    view.read_store = true;
    return view;
  }
  // Chunks are in order: find the one holding after + 1.
  auto it = std::partition_point(window_.begin(), window_.end(),
                                 [after](const auto& c) { return c->last_sequence() <= after; });
  for (; it != window_.end() && view.chunks.size() < max_chunks; ++it) view.chunks.push_back(*it);
  return view;
}

uint64_t JobStream::WaitAfter(int64_t after, Waker wake) {
  absl::MutexLock lock(&mu_);
  if (after < LastLocked() || finished_) return 0;
  const uint64_t token = next_token_++;
  wakers_.emplace(token, std::move(wake));
  return token;
}

void JobStream::CancelWait(uint64_t token) {
  Waker dropped;  // Destroyed outside the lock: it may own its watcher.
  absl::MutexLock lock(&mu_);
  auto it = wakers_.find(token);
  if (it == wakers_.end()) return;
  dropped = std::move(it->second);
  wakers_.erase(it);
}

StreamRegistry::StreamRegistry() : delivery_thread_([this] { DeliveryLoop(); }) {}

StreamRegistry::~StreamRegistry() {
  {
    absl::MutexLock lock(&delivery_mu_);
    stopping_ = true;
  }
  delivery_thread_.join();
}

void StreamRegistry::Deliver(Delivery delivery) {
  absl::MutexLock lock(&delivery_mu_);
  deliveries_.push_back(std::move(delivery));
}

void StreamRegistry::PublishLater(std::shared_ptr<JobStream> stream,
                                  std::shared_ptr<const EventBatch> batch) {
  Deliver({std::move(stream), std::move(batch), 0});
}

void StreamRegistry::FinishLater(std::shared_ptr<JobStream> stream, int64_t stored_last) {
  Deliver({std::move(stream), nullptr, stored_last});
}

void StreamRegistry::DeliveryLoop() {
  for (;;) {
    std::deque<Delivery> batch;
    {
      absl::MutexLock lock(&delivery_mu_);
      const auto ready = [this]() ABSL_SHARED_LOCKS_REQUIRED(delivery_mu_) {
        return stopping_ || !deliveries_.empty();
      };
      delivery_mu_.Await(absl::Condition(&ready));
      if (deliveries_.empty()) return;  // Stopping, and nothing left.
      batch.swap(deliveries_);
    }
    for (Delivery& d : batch) {
      if (d.batch != nullptr) {
        d.stream->Publish(std::move(d.batch));
      } else {
        d.stream->Finish(d.stored_last);
      }
    }
  }
}

std::shared_ptr<JobStream> StreamRegistry::Open(int64_t job_id, const std::string& job_name,
                                                int64_t stored_last) {
  absl::MutexLock lock(&mu_);
  std::shared_ptr<JobStream>& stream = streams_[job_id];
  if (stream == nullptr) stream = std::make_shared<JobStream>(job_name, stored_last);
  return stream;
}

std::shared_ptr<JobStream> StreamRegistry::Find(int64_t job_id) const {
  absl::MutexLock lock(&mu_);
  auto it = streams_.find(job_id);
  return it == streams_.end() ? nullptr : it->second;
}

std::vector<int64_t> StreamRegistry::JobIds() const {
  std::vector<int64_t> ids;
  absl::MutexLock lock(&mu_);
  ids.reserve(streams_.size());
  for (const auto& [id, stream] : streams_) ids.push_back(id);
  return ids;
}

void StreamRegistry::Remove(int64_t job_id, const JobStream* stream) {
  std::shared_ptr<JobStream> removed;  // Released outside the lock.
  absl::MutexLock lock(&mu_);
  auto it = streams_.find(job_id);
  if (it == streams_.end() || it->second.get() != stream) return;
  removed = std::move(it->second);
  streams_.erase(it);
}

void StreamRegistry::Finish(int64_t job_id, int64_t stored_last) {
  std::shared_ptr<JobStream> stream;
  {
    absl::MutexLock lock(&mu_);
    auto it = streams_.find(job_id);
    if (it == streams_.end()) return;
    stream = std::move(it->second);
    streams_.erase(it);
  }
  stream->Finish(stored_last);
}

void StreamRegistry::WakeAll() {
  std::vector<std::shared_ptr<JobStream>> all;
  {
    absl::MutexLock lock(&mu_);
    for (const auto& [id, stream] : streams_) all.push_back(stream);
  }
  for (const auto& stream : all) stream->WakeAll();
}

}  // namespace policy_reuse::server
