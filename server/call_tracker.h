// Counts the calls in flight, so that a graceful stop can end the moment
// the last one has finished.
//
// Why: grpc::Server::Shutdown(deadline) also waits for the transports of
// idle client connections to close, which with gRPC 1.51 takes about 5 s
// after the GOAWAY whatever is in flight (or up to the deadline when that
// is sooner). prserver instead waits here until no call is in flight (or
// the grace period ends), then calls Shutdown with a deadline of now, which
// closes the idle connections at once.
//
// Thread-safety: every method may be called from any thread. The factory
// must outlive the server (the server owns it once it is registered).
#ifndef POLICY_REUSE_SERVER_CALL_TRACKER_H_
#define POLICY_REUSE_SERVER_CALL_TRACKER_H_

#include "absl/base/thread_annotations.h"
#include "absl/synchronization/mutex.h"
#include "absl/time/time.h"
#include "grpcpp/support/server_interceptor.h"

namespace policy_reuse::server {

class CallTracker final : public grpc::experimental::ServerInterceptorFactoryInterface {
 public:
  grpc::experimental::Interceptor* CreateServerInterceptor(
      grpc::experimental::ServerRpcInfo* info) override;

  // Blocks until no call is in flight or `deadline` passes; true if idle.
  bool WaitUntilIdle(absl::Time deadline);

 private:
  friend class TrackedCall;
  void Started();
  void Ended();

  absl::Mutex mu_;
  int in_flight_ ABSL_GUARDED_BY(mu_) = 0;
};

}  // namespace policy_reuse::server

#endif  // POLICY_REUSE_SERVER_CALL_TRACKER_H_
