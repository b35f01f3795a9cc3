// The standard gRPC health service (grpc.health.v1.Health), served from
// code generated from grpc-proto's health.proto so that server reflection
// can resolve it (gRPC's built-in health service has no descriptor there,
// and grpcurl then reports the service as not exposed).
//
// Known service names: "" (the whole server) and every name passed to the
// constructor; anything else is NOT_FOUND for Check and SERVICE_UNKNOWN for
// Watch. All report SERVING until Shutdown(), then NOT_SERVING.
//
// Health is never authenticated: load balancers and orchestrators probe it
// without credentials, and it reveals nothing but the serving status.
//
// Thread-safety: every method may be called from any thread.
#ifndef POLICY_REUSE_SERVER_HEALTH_SERVICE_H_
#define POLICY_REUSE_SERVER_HEALTH_SERVICE_H_

#include <set>
#include <string>
#include <vector>

#include "absl/base/thread_annotations.h"
#include "absl/synchronization/mutex.h"
#include "grpc/health/v1/health.grpc.pb.h"

namespace policy_reuse::server {

class HealthService final : public grpc::health::v1::Health::Service {
 public:
  explicit HealthService(std::vector<std::string> services);

  // Every service turns NOT_SERVING; open Watch calls send that and end
  // with OK at once, so they never hold up the server's shutdown.
  void Shutdown();

  grpc::Status Check(grpc::ServerContext* context,
                     const grpc::health::v1::HealthCheckRequest* request,
                     grpc::health::v1::HealthCheckResponse* response) override;
  grpc::Status Watch(grpc::ServerContext* context,
                     const grpc::health::v1::HealthCheckRequest* request,
                     grpc::ServerWriter<grpc::health::v1::HealthCheckResponse>* writer) override;

 private:
  const std::set<std::string> services_;
  absl::Mutex mu_;
  bool shutting_down_ ABSL_GUARDED_BY(mu_) = false;
};

}  // namespace policy_reuse::server

#endif  // POLICY_REUSE_SERVER_HEALTH_SERVICE_H_
