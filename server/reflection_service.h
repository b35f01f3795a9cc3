// Server reflection (grpc.reflection.v1 and v1alpha) over the generated
// descriptor pool, so that grpcurl and similar tools can list and call every
// service prserver serves: policyreuse.v1, grpc.health.v1 and reflection
// itself.
//
// prserver serves its own instead of gRPC's plugin for two reasons: the
// plugin's v1alpha only (grpcurl >= 1.8.8 asks for v1 first), and with auth
// on, reflection must require the token too (it describes the whole API),
// which the plugin cannot check. With `auth` null, reflection is open.
//
// Per request it answers like gRPC's own implementation: a file is sent
// with every file it depends on, transitively.
//
// Thread-safety: immutable after construction; any number of streams.
#ifndef POLICY_REUSE_SERVER_REFLECTION_SERVICE_H_
#define POLICY_REUSE_SERVER_REFLECTION_SERVICE_H_

#include <string>
#include <vector>

#include "grpc/reflection/v1/reflection.grpc.pb.h"
#include "grpc/reflection/v1alpha/reflection.grpc.pb.h"
#include "server/auth.h"
#include "server/idle_streams.h"

namespace policy_reuse::server {

struct ReflectionOptions {
  // Full names of the services to list, e.g. "policyreuse.v1.PolicyReuse".
  std::vector<std::string> services;
  // When set and enabled, every stream must carry a valid token.
  const Authenticator* auth = nullptr;
  // When set, streams register here, to be cancelled at shutdown (a
  // reflection stream otherwise waits in Read() for as long as the client
  // keeps it open). Not owned.
  IdleStreams* idle_streams = nullptr;
};

class ReflectionV1Service final : public grpc::reflection::v1::ServerReflection::Service {
 public:
  explicit ReflectionV1Service(ReflectionOptions options) : options_(std::move(options)) {}
  grpc::Status ServerReflectionInfo(
      grpc::ServerContext* context,
      grpc::ServerReaderWriter<grpc::reflection::v1::ServerReflectionResponse,
                               grpc::reflection::v1::ServerReflectionRequest>* stream) override;

 private:
  const ReflectionOptions options_;
};

class ReflectionV1AlphaService final : public grpc::reflection::v1alpha::ServerReflection::Service {
 public:
  explicit ReflectionV1AlphaService(ReflectionOptions options) : options_(std::move(options)) {}
  grpc::Status ServerReflectionInfo(
      grpc::ServerContext* context,
      grpc::ServerReaderWriter<grpc::reflection::v1alpha::ServerReflectionResponse,
                               grpc::reflection::v1alpha::ServerReflectionRequest>* stream)
      override;

 private:
  const ReflectionOptions options_;
};

}  // namespace policy_reuse::server

#endif  // POLICY_REUSE_SERVER_REFLECTION_SERVICE_H_
