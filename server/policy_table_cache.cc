#include "server/policy_table_cache.h"

namespace policy_reuse::server {

PolicyVersion PolicyVersion::Of(const std::string& id, const policyreuse::v1::Policy& meta) {
  return PolicyVersion{id, meta.checksum(), meta.create_time().seconds(),
                       meta.create_time().nanos()};
}

std::shared_ptr<const QTable> PolicyTableCache::Find(const PolicyVersion& version) {
  absl::MutexLock lock(&mu_);
  auto it = by_id_.find(version.id);
  if (it == by_id_.end() || !(it->second->version == version)) return nullptr;
  lru_.splice(lru_.begin(), lru_, it->second);
  return it->second->table;
}

void PolicyTableCache::Insert(const PolicyVersion& version, std::shared_ptr<const QTable> table) {
  const int64_t size = BytesOf(*table);
  absl::MutexLock lock(&mu_);
  if (auto it = by_id_.find(version.id); it != by_id_.end()) EraseLocked(it->second);
  if (size > capacity_bytes_) return;
  while (!lru_.empty() && bytes_ + size > capacity_bytes_) EraseLocked(std::prev(lru_.end()));
  lru_.push_front(Entry{version, std::move(table)});
  by_id_[version.id] = lru_.begin();
  bytes_ += size;
}

int64_t PolicyTableCache::size() const {
  absl::MutexLock lock(&mu_);
  return static_cast<int64_t>(lru_.size());
}

int64_t PolicyTableCache::bytes() const {
  absl::MutexLock lock(&mu_);
  return bytes_;
}

void PolicyTableCache::EraseLocked(Lru::iterator it) {
  bytes_ -= BytesOf(*it->table);
  by_id_.erase(it->version.id);
  lru_.erase(it);
}

}  // namespace policy_reuse::server
