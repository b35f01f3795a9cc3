#include "server/http/event_stream.h"

#include <algorithm>
#include <memory>

#include "absl/strings/str_cat.h"
#include "absl/synchronization/mutex.h"
#include "absl/time/time.h"
#include "google/protobuf/util/json_util.h"
#include "server/job_lifecycle.h"

namespace policy_reuse::server::http {
namespace {

namespace pb = policyreuse::v1;

constexpr int kEventsPerRead = 1000;

// Set once by the stream's waker (on whatever thread changed the stream).
struct Wakeup {
  absl::Mutex mu;
  bool woken ABSL_GUARDED_BY(mu) = false;
};

std::string Quote(absl::string_view message) {
  std::string out = "\"";
  for (const char c : message) {
    if (c == '"' || c == '\\') out += '\\';
    if (c == '\n' || c == '\r') {
      out += ' ';
      continue;
    }
    out += c;
  }
  return out + "\"";
}

}  // namespace

std::string SseMessage(const pb::JobEvent& event) {
  google::protobuf::util::JsonPrintOptions options;
  options.always_print_primitive_fields = true;
  std::string json;
  if (!google::protobuf::util::MessageToJsonString(event, &json, options).ok()) json = "{}";
  return absl::StrCat("id: ", event.sequence(), "\ndata: ", json, "\n\n");
}

FollowEnd FollowJobEvents(Store& store, StreamRegistry& streams, int64_t job_id, int64_t after,
                          const std::atomic<bool>& stopping, int keepalive_ms,
                          absl::FunctionRef<bool(absl::string_view)> write) {
  const auto fail = [&](const absl::Status& status) {
    write(absl::StrCat("event: error\ndata: {\"message\":", Quote(status.message()), "}\n\n"));
    return FollowEnd::kError;
  };
  // First, so that a client sees the stream open before the first event.
  if (!write(": events\n\n")) return FollowEnd::kClientGone;
  for (;;) {
    if (stopping.load()) {
      write(absl::StrCat("event: shutdown\ndata: {\"after\":", after, "}\n\n"));
      return FollowEnd::kStopping;
    }
    auto events = store.ReadEvents(job_id, after, kEventsPerRead);
    if (!events.ok()) return fail(events.status());
    if (!events->empty()) {
      std::string out;
      for (const pb::JobEvent& event : *events) out += SseMessage(event);
      if (!write(out)) return FollowEnd::kClientGone;
      after = events->back().sequence();
      continue;
    }
    // Everything stored is sent. Ended: done. Else wait on the job's stream
    // (opened as WatchJob opens it, so a queued job has one too).
    auto job = store.GetJob(job_id);
    if (!job.ok()) return fail(job.status());
    if (IsTerminal(job->state())) {
      if (job->last_sequence() > after) continue;
      return write("event: end\ndata: {}\n\n") ? FollowEnd::kJobEnded : FollowEnd::kClientGone;
    }
    std::shared_ptr<JobStream> stream = streams.Open(job_id, job->name(), job->last_sequence());
    job = store.GetJob(job_id);
    if (!job.ok()) return fail(job.status());
    if (IsTerminal(job->state())) {
      // Ended by someone who could not see this stream: it will never
      // finish. The store has the rest.
      streams.Remove(job_id, stream.get());
      continue;
    }
    auto wakeup = std::make_shared<Wakeup>();
    const uint64_t token = stream->WaitAfter(after, [wakeup] {
      absl::MutexLock lock(&wakeup->mu);
      wakeup->woken = true;
    });
    if (token == 0) continue;  // Something to read already.
    // In slices, so that a shutdown that raced the waker is seen soon.
    bool woken = false;
    const absl::Time keepalive = absl::Now() + absl::Milliseconds(keepalive_ms);
    while (!woken && !stopping.load() && absl::Now() < keepalive) {
      absl::MutexLock lock(&wakeup->mu);
      woken =
          wakeup->mu.AwaitWithTimeout(absl::Condition(&wakeup->woken),
                                      std::min(absl::Milliseconds(500), keepalive - absl::Now()));
    }
    if (!woken && stopping.load()) {
      stream->CancelWait(token);
      continue;
    }
    if (!woken) {
      stream->CancelWait(token);
      if (!write(":\n\n")) return FollowEnd::kClientGone;
    }
  }
}

}  // namespace policy_reuse::server::http
