#include "client/watch.h"

#include <algorithm>
#include <thread>

namespace prclient {

namespace pb = ::policyreuse::v1;

bool IsRetryable(const grpc::Status& status) {
  // UNAVAILABLE: the connection dropped or the server is restarting.
  // CANCELLED: this client never cancels a watch, so it came from the
  // server (which cancels open calls when its shutdown grace runs out) or
  // a proxy in between; the job itself is unaffected.
  return status.error_code() == grpc::StatusCode::UNAVAILABLE ||
         status.error_code() == grpc::StatusCode::CANCELLED;
}

grpc::Status WatchEvents(Connection& connection, const std::string& job,
                         const WatchOptions& options,
                         const std::function<void(const pb::JobEvent&)>& on_event,
                         const std::function<void(const Reconnect&)>& on_reconnect) {
  int64_t last_sequence = options.after_sequence;
  int failures = 0;
  while (true) {
    pb::WatchJobRequest request;
    request.set_name(job);
    request.set_after_sequence(last_sequence);
    auto context = connection.StreamContext();
    auto reader = connection.stub().WatchJob(context.get(), request);
    pb::JobEvent event;
    bool delivered = false;
    while (reader->Read(&event)) {
      if (event.sequence() <= last_sequence) continue;
      last_sequence = event.sequence();
      delivered = true;
      on_event(event);
    }
    grpc::Status status = reader->Finish();
    if (status.ok() || !IsRetryable(status)) return status;
    if (delivered) failures = 0;
    if (failures >= options.max_reconnects) return status;
    const auto delay =
        std::min(options.max_backoff, options.initial_backoff * (1 << std::min(failures, 20)));
    ++failures;
    if (on_reconnect) on_reconnect(Reconnect{status, failures, last_sequence, delay});
    std::this_thread::sleep_for(delay);
  }
}

}  // namespace prclient
