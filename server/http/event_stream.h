// A job's events as Server-Sent Events, read the way WatchJob reads them:
// from the store, which holds every event a job stream publishes before it
// is published, waiting on the job's live stream (job_stream.h) for the
// next batch when everything stored has been sent.
//
// Each event is one SSE message: "id: <sequence>" and "data: <JobEvent as
// protobuf JSON>". So a browser's EventSource resumes a dropped connection
// by itself with a Last-Event-ID header, and any client can with ?after=.
// After the job's last event comes "event: end"; an idle stream gets a ":"
// comment every keepalive, which is how a closed connection is noticed.
//
// Thread safety: FollowJobEvents blocks its calling thread until the stream
// ends; any number may run at once.
#ifndef POLICY_REUSE_SERVER_HTTP_EVENT_STREAM_H_
#define POLICY_REUSE_SERVER_HTTP_EVENT_STREAM_H_

#include <atomic>
#include <cstdint>
#include <string>

#include "absl/functional/function_ref.h"
#include "absl/strings/string_view.h"
#include "server/job_stream.h"
#include "server/store.h"

namespace policy_reuse::server::http {

enum class FollowEnd {
  kJobEnded,    // The last event and "event: end" were written.
  kClientGone,  // `write` returned false.
  kStopping,    // `stopping` turned true (sent as "event: shutdown").
  kError,       // The store failed (sent as "event: error").
};

// Writes the events of job `job_id` after sequence `after` with `write`,
// which returns false when the client has gone. The job must exist.
FollowEnd FollowJobEvents(Store& store, StreamRegistry& streams, int64_t job_id, int64_t after,
                          const std::atomic<bool>& stopping, int keepalive_ms,
                          absl::FunctionRef<bool(absl::string_view)> write);

// One SSE message for `event`.
std::string SseMessage(const policyreuse::v1::JobEvent& event);

}  // namespace policy_reuse::server::http

#endif  // POLICY_REUSE_SERVER_HTTP_EVENT_STREAM_H_
