// WatchJob and WatchJobBatches: one gRPC callback reactor per watcher.
//
// A watcher holds no thread. It sends the events of the job's live stream
// (job_stream.h) straight from the bytes every watcher shares
// (event_wire.h); when it has fallen behind the stream's window, or the job
// has ended, it reads the events back from the store on the streaming
// executor; when it has sent everything, it leaves a waker on the stream and
// costs nothing until the next batch. It writes one message at a time, as
// fast as its client reads, so a slow client only falls further behind into
// the store and never holds the job.
//
// The call ends OK after the job's last event, UNAVAILABLE (naming the
// after_sequence to resume from) when the server shuts down, NOT_FOUND when
// the job does not exist, and CANCELLED when the client goes away.
#ifndef POLICY_REUSE_SERVER_WATCH_REACTOR_H_
#define POLICY_REUSE_SERVER_WATCH_REACTOR_H_

#include <atomic>
#include <cstdint>

#include "grpcpp/support/byte_buffer.h"
#include "grpcpp/support/server_callback.h"
#include "server/executor.h"
#include "server/job_stream.h"
#include "server/store.h"
#include "server/watcher_limits.h"

namespace policy_reuse::server {

// What every watch shares; must outlive them all (the server's Shutdown
// waits for the calls to end).
struct WatchContext {
  Store& store;
  StreamRegistry& streams;
  Executor& executor;
  const std::atomic<bool>& shutting_down;
  // The nice value the threads serving watchers run at (thread_priority.h).
  int nice = 0;
};

enum class WatchForm {
  kOneEventPerMessage,  // WatchJob: a JobEvent per message.
  kBatches,             // WatchJobBatches: WatchJobBatchesResponse messages.
};

struct WatchOptions {
  // Limits of one WatchJobBatchesResponse.
  int64_t max_events_per_message = 4096;
  size_t max_message_bytes = size_t{1} << 20;
};

// Starts watching job `job_id` after event `after` (validated by the
// caller). The reactor owns itself and `slot`, and frees both when the call
// is done.
grpc::ServerWriteReactor<grpc::ByteBuffer>* StartWatch(WatchContext& context, int64_t job_id,
                                                       int64_t after, WatchForm form,
                                                       const WatchOptions& options,
                                                       WatcherLimits::Slot slot);

// A reactor that ends the call at once with `status` (a request refused).
grpc::ServerWriteReactor<grpc::ByteBuffer>* RefuseWatch(grpc::Status status);

}  // namespace policy_reuse::server

#endif  // POLICY_REUSE_SERVER_WATCH_REACTOR_H_
