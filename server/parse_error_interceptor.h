// Turns gRPC's answer to a request that does not parse into one a client
// can act on.
//
// gRPC C++ parses a request before the handler runs; when parsing fails it
// answers INTERNAL with an empty message (protobuf's InitializationError
// string, empty in proto3). The common cause is a string field that is not
// valid UTF-8, which proto3 forbids. The handler never sees such a request,
// so the status is rewritten on its way out: INVALID_ARGUMENT naming the
// request type and the likely cause. (Which field cannot be known: the
// bytes that failed to parse are gone by then.)
//
// Thread-safety: one interceptor per call, as gRPC creates them.
#ifndef POLICY_REUSE_SERVER_PARSE_ERROR_INTERCEPTOR_H_
#define POLICY_REUSE_SERVER_PARSE_ERROR_INTERCEPTOR_H_

#include "grpcpp/support/server_interceptor.h"

namespace policy_reuse::server {

class ParseErrorInterceptorFactory final
    : public grpc::experimental::ServerInterceptorFactoryInterface {
 public:
  grpc::experimental::Interceptor* CreateServerInterceptor(
      grpc::experimental::ServerRpcInfo* info) override;
};

}  // namespace policy_reuse::server

#endif  // POLICY_REUSE_SERVER_PARSE_ERROR_INTERCEPTOR_H_
