// The log lines of an operation that fails again and again while a
// resource is out of reach (idle workers claiming jobs while PostgreSQL is
// down, several times a second): one line when it starts failing, then at
// most one per `every` with the number of failures since, and one when it
// works again. So a long outage costs a few lines, and its start, its
// length and its end are all in the log.
//
// Thread safety: all methods may be called from any thread; the lines come
// back to the caller, which logs them outside any lock of its own.
#ifndef POLICY_REUSE_SERVER_FAILURE_LOG_H_
#define POLICY_REUSE_SERVER_FAILURE_LOG_H_

#include <cstdint>
#include <optional>
#include <string>

#include "absl/base/thread_annotations.h"
#include "absl/status/status.h"
#include "absl/synchronization/mutex.h"
#include "absl/time/time.h"

namespace policy_reuse::server {

class FailureLog {
 public:
  // `what` names the operation in the lines ("claim jobs").
  FailureLog(std::string what, absl::Duration every) : what_(std::move(what)), every_(every) {}

  // A failure at `now`: the line to log (the first of a run of failures,
  // or the first after `every` since the last line), or nullopt.
  std::optional<std::string> Failed(const absl::Status& error, absl::Time now);
  // A success at `now`: the line to log after failures, else nullopt.
  std::optional<std::string> Succeeded(absl::Time now);

 private:
  const std::string what_;
  const absl::Duration every_;
  absl::Mutex mu_;
  int64_t failures_ ABSL_GUARDED_BY(mu_) = 0;  // In this run; 0: working.
  int64_t unlogged_ ABSL_GUARDED_BY(mu_) = 0;  // Since the last line.
  absl::Time first_ ABSL_GUARDED_BY(mu_);
  absl::Time logged_ ABSL_GUARDED_BY(mu_);
};

}  // namespace policy_reuse::server

#endif  // POLICY_REUSE_SERVER_FAILURE_LOG_H_
