// Caps on open WatchJob streams, per job and in total.
//
// Each open watch holds a server thread and, while its job runs, a cursor
// into the job's event window; without a cap, a client could open watches
// until the server ran out of threads or memory.
//
// Thread-safety: every method may be called from any thread.
#ifndef POLICY_REUSE_SERVER_WATCHER_LIMITS_H_
#define POLICY_REUSE_SERVER_WATCHER_LIMITS_H_

#include <cstdint>
#include <map>

#include "absl/base/thread_annotations.h"
#include "absl/status/status.h"
#include "absl/synchronization/mutex.h"

namespace policy_reuse::server {

// Defaults of --max_watchers_per_job and --max_watchers.
inline constexpr int kDefaultMaxWatchersPerJob = 100;
inline constexpr int kDefaultMaxWatchers = 1000;

class WatcherLimits {
 public:
  WatcherLimits(int per_job, int total) : per_job_(per_job), total_(total) {}

  // A held place; releases it when destroyed.
  class Slot {
   public:
    Slot() = default;
    Slot(Slot&& other) noexcept : limits_(other.limits_), job_id_(other.job_id_) {
      other.limits_ = nullptr;
    }
    Slot& operator=(Slot&& other) noexcept;
    ~Slot();

   private:
    friend class WatcherLimits;
    Slot(WatcherLimits* limits, int64_t job_id) : limits_(limits), job_id_(job_id) {}
    WatcherLimits* limits_ = nullptr;
    int64_t job_id_ = 0;
  };

  // A place for one more watcher of `job_id`, or RESOURCE_EXHAUSTED naming
  // the limit that was reached.
  absl::Status Acquire(int64_t job_id, Slot* slot);

 private:
  void Release(int64_t job_id);

  const int per_job_;
  const int total_;
  absl::Mutex mu_;
  int open_ ABSL_GUARDED_BY(mu_) = 0;
  std::map<int64_t, int> per_job_open_ ABSL_GUARDED_BY(mu_);
};

}  // namespace policy_reuse::server

#endif  // POLICY_REUSE_SERVER_WATCHER_LIMITS_H_
