#include "server/idle_streams.h"

namespace policy_reuse::server {

IdleStreams::Registration::Registration(IdleStreams* streams, grpc::ServerContext* context)
    : streams_(streams), context_(context) {
  absl::MutexLock lock(&streams_->mu_);
  if (streams_->cancelled_) return;
  streams_->contexts_.insert(context_);
  ok_ = true;
}

IdleStreams::Registration::~Registration() {
  absl::MutexLock lock(&streams_->mu_);
  streams_->contexts_.erase(context_);
}

void IdleStreams::CancelAll() {
  absl::MutexLock lock(&mu_);
  cancelled_ = true;
  // Under the lock, so that no context is destroyed while it is cancelled
  // (its Registration's destructor waits for the lock first).
  for (grpc::ServerContext* context : contexts_) context->TryCancel();
}

}  // namespace policy_reuse::server
