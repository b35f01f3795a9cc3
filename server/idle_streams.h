// Open streams that hold no work, cancelled when shutdown begins.
//
// A reflection stream spends its life blocked in Read(), waiting for the
// client's next question; a synchronous handler cannot be woken from there
// except by cancelling its call. Without this, one grpcurl-like tool that
// keeps its reflection stream open would hold a graceful stop for the whole
// grace period.
//
// Thread-safety: every method may be called from any thread.
#ifndef POLICY_REUSE_SERVER_IDLE_STREAMS_H_
#define POLICY_REUSE_SERVER_IDLE_STREAMS_H_

#include <set>

#include "absl/base/thread_annotations.h"
#include "absl/synchronization/mutex.h"
#include "grpcpp/server_context.h"

namespace policy_reuse::server {

class IdleStreams {
 public:
  // Registers `context` for the life of this object; `ok()` is false when
  // shutdown has already begun (the caller should then end the call).
  class Registration {
   public:
    Registration(IdleStreams* streams, grpc::ServerContext* context);
    ~Registration();
    Registration(const Registration&) = delete;
    Registration& operator=(const Registration&) = delete;
    bool ok() const { return ok_; }

   private:
    IdleStreams* const streams_;
    grpc::ServerContext* const context_;
    bool ok_ = false;
  };

  // Cancels every registered call, and refuses registrations from now on.
  void CancelAll();

 private:
  absl::Mutex mu_;
  bool cancelled_ ABSL_GUARDED_BY(mu_) = false;
  std::set<grpc::ServerContext*> contexts_ ABSL_GUARDED_BY(mu_);
};

}  // namespace policy_reuse::server

#endif  // POLICY_REUSE_SERVER_IDLE_STREAMS_H_
