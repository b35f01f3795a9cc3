#include "server/call_tracker.h"

namespace policy_reuse::server {

// Lives exactly as long as its call: gRPC creates it when the call starts
// and destroys it when the call's last operation is done.
class TrackedCall final : public grpc::experimental::Interceptor {
 public:
  explicit TrackedCall(CallTracker* tracker) : tracker_(tracker) { tracker_->Started(); }
  ~TrackedCall() override { tracker_->Ended(); }
  void Intercept(grpc::experimental::InterceptorBatchMethods* methods) override {
    methods->Proceed();
  }

 private:
  CallTracker* const tracker_;
};

grpc::experimental::Interceptor* CallTracker::CreateServerInterceptor(
    grpc::experimental::ServerRpcInfo*) {
  return new TrackedCall(this);
}

void CallTracker::Started() {
  absl::MutexLock lock(&mu_);
  ++in_flight_;
}

void CallTracker::Ended() {
  absl::MutexLock lock(&mu_);
  --in_flight_;
}

bool CallTracker::WaitUntilIdle(absl::Time deadline) {
  absl::MutexLock lock(&mu_);
  const auto idle = [this]() ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_) { return in_flight_ == 0; };
  return mu_.AwaitWithDeadline(absl::Condition(&idle), deadline);
}

}  // namespace policy_reuse::server
