#include "server/health_service.h"

#include "absl/time/time.h"

namespace policy_reuse::server {

using grpc::health::v1::HealthCheckRequest;
using grpc::health::v1::HealthCheckResponse;

HealthService::HealthService(std::vector<std::string> services)
    : services_(services.begin(), services.end()) {}

void HealthService::Shutdown() {
  absl::MutexLock lock(&mu_);
  shutting_down_ = true;
}

grpc::Status HealthService::Check(grpc::ServerContext*, const HealthCheckRequest* request,
                                  HealthCheckResponse* response) {
  if (!request->service().empty() && services_.count(request->service()) == 0) {
    return grpc::Status(grpc::StatusCode::NOT_FOUND, "unknown service");
  }
  absl::MutexLock lock(&mu_);
  response->set_status(shutting_down_ ? HealthCheckResponse::NOT_SERVING
                                      : HealthCheckResponse::SERVING);
  return grpc::Status::OK;
}

grpc::Status HealthService::Watch(grpc::ServerContext* context, const HealthCheckRequest* request,
                                  grpc::ServerWriter<HealthCheckResponse>* writer) {
  const bool known = request->service().empty() || services_.count(request->service()) > 0;
  HealthCheckResponse response;
  if (!known) {
    // The status of an unknown service never changes here, so there is
    // nothing more to send; the stream stays open as the protocol asks,
    // until the client leaves or the server stops.
    response.set_status(HealthCheckResponse::SERVICE_UNKNOWN);
  }
  bool stopping = false;
  {
    absl::MutexLock lock(&mu_);
    stopping = shutting_down_;
  }
  if (known) {
    response.set_status(stopping ? HealthCheckResponse::NOT_SERVING : HealthCheckResponse::SERVING);
  }
  if (!writer->Write(response)) return grpc::Status(grpc::StatusCode::CANCELLED, "client left");
  // The only change there is: SERVING to NOT_SERVING at shutdown. Wake at
  // least every 200 ms to notice a client that went away (a sync handler
  // gets no callback for it).
  {
    absl::MutexLock lock(&mu_);
    while (!shutting_down_) {
      if (context->IsCancelled()) return grpc::Status(grpc::StatusCode::CANCELLED, "client left");
      mu_.AwaitWithTimeout(absl::Condition(&shutting_down_), absl::Milliseconds(200));
    }
  }
  if (!stopping && known) {
    response.set_status(HealthCheckResponse::NOT_SERVING);
    writer->Write(response);
  }
  return grpc::Status::OK;
}

}  // namespace policy_reuse::server
