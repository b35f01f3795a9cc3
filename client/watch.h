// Following a job's event stream across dropped connections.
//
// WatchJob replays stored events after `after_sequence`, then live ones
// until the job ends. When the stream breaks (UNAVAILABLE or CANCELLED: the
// server restarted, a proxy dropped the connection), the watcher calls again with
// the last sequence it saw, so the caller sees every event exactly once.
#ifndef POLICY_REUSE_CLIENT_WATCH_H_
#define POLICY_REUSE_CLIENT_WATCH_H_

#include <grpcpp/support/status.h>

#include <chrono>
#include <cstdint>
#include <functional>
#include <string>

#include "client/connection.h"
#include "policyreuse/v1/policy_reuse.pb.h"

namespace prclient {

struct WatchOptions {
  int64_t after_sequence = 0;
  // Consecutive failed attempts allowed before giving up; the count starts
  // over whenever an attempt delivers an event.
  int max_reconnects = 8;
  // Backoff before reconnect attempt n (0-based): initial * 2^n, at most max.
  std::chrono::milliseconds initial_backoff{500};
  std::chrono::milliseconds max_backoff{8000};
};

// Why and when the watcher reconnects, for the user to see.
struct Reconnect {
  grpc::Status cause;
  int attempt = 0;  // 1-based.
  int64_t after_sequence = 0;
  std::chrono::milliseconds delay{0};
};

// Delivers events in sequence order until the stream ends cleanly (OK: the
// job has ended) or fails in a way reconnecting cannot help, or the
// reconnects run out; returns that final status. Events at or below a
// sequence already delivered are dropped, in case a server replays.
grpc::Status WatchEvents(Connection& connection, const std::string& job,
                         const WatchOptions& options,
                         const std::function<void(const policyreuse::v1::JobEvent&)>& on_event,
                         const std::function<void(const Reconnect&)>& on_reconnect);

// Whether a failed stream is worth calling again.
bool IsRetryable(const grpc::Status& status);

}  // namespace prclient

#endif  // POLICY_REUSE_CLIENT_WATCH_H_
