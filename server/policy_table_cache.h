// Decoded Q tables of library policies, kept for the jobs that reuse them.
//
// Most jobs reuse the same few policies. Reading a table from the store,
// checking its CRC-32 and decoding it each time was a third of a paper
// job's cost outside learning (docs/performance.md, "Paper jobs"), and the
// same work again for every job that names the policy.
//
// An entry is found by its version, not only its id: policy ids can be
// used again after a delete (and on a shared store another replica may have
// done it), so a cached table stands for the stored policy only while that
// policy has the same id, checksum and creation time (PolicyVersion). The
// caller reads the policy's metadata (a small row) to know its version and
// reads the table only on a miss.
//
// Least recently used entries go first once the tables held pass
// `capacity_bytes`; a table larger than the capacity is not kept. A capacity
// of 0 keeps nothing.
//
// Thread-safe. Tables are handed out as shared_ptr<const QTable>: one a job
// holds stays valid when the cache drops it.
#ifndef POLICY_REUSE_SERVER_POLICY_TABLE_CACHE_H_
#define POLICY_REUSE_SERVER_POLICY_TABLE_CACHE_H_

#include <cstdint>
#include <list>
#include <memory>
#include <string>
#include <utility>

#include "absl/base/thread_annotations.h"
#include "absl/container/flat_hash_map.h"
#include "absl/synchronization/mutex.h"
#include "common/q_table.h"
#include "policyreuse/v1/policy_reuse.pb.h"

namespace policy_reuse::server {

// What makes a stored policy's table the same table: its id, checksum and
// creation time.
struct PolicyVersion {
  std::string id;
  uint32_t checksum = 0;
  int64_t create_seconds = 0;
  int32_t create_nanos = 0;

  static PolicyVersion Of(const std::string& id, const policyreuse::v1::Policy& meta);
  friend bool operator==(const PolicyVersion&, const PolicyVersion&) = default;
};

// The default --policy_cache_bytes: room for the tables of a few large
// domains (a 1024x1024 map's table is 32 MiB), or thousands of small ones.
inline constexpr int64_t kDefaultPolicyCacheBytes = int64_t{256} << 20;

class PolicyTableCache {
 public:
  explicit PolicyTableCache(int64_t capacity_bytes) : capacity_bytes_(capacity_bytes) {}
  PolicyTableCache(const PolicyTableCache&) = delete;
  PolicyTableCache& operator=(const PolicyTableCache&) = delete;

  // The table cached for exactly `version`, or null.
  std::shared_ptr<const QTable> Find(const PolicyVersion& version) ABSL_LOCKS_EXCLUDED(mu_);

  // Keeps `table` as the one of `version`, in place of any other version of
  // the same id.
  void Insert(const PolicyVersion& version, std::shared_ptr<const QTable> table)
      ABSL_LOCKS_EXCLUDED(mu_);

  // Tables held and their bytes, for tests and logs.
  int64_t size() const ABSL_LOCKS_EXCLUDED(mu_);
  int64_t bytes() const ABSL_LOCKS_EXCLUDED(mu_);

  // What a table takes in the cache.
  static int64_t BytesOf(const QTable& table) {
    return static_cast<int64_t>(table.values().size() * sizeof(double));
  }

 private:
  struct Entry {
    PolicyVersion version;
    std::shared_ptr<const QTable> table;
  };
  using Lru = std::list<Entry>;  // Most recently used first.

  void EraseLocked(Lru::iterator it) ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);

  const int64_t capacity_bytes_;
  mutable absl::Mutex mu_;
  Lru lru_ ABSL_GUARDED_BY(mu_);
  absl::flat_hash_map<std::string, Lru::iterator> by_id_ ABSL_GUARDED_BY(mu_);
  int64_t bytes_ ABSL_GUARDED_BY(mu_) = 0;
};

}  // namespace policy_reuse::server

#endif  // POLICY_REUSE_SERVER_POLICY_TABLE_CACHE_H_
