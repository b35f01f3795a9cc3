// A client that uses a server the way grpcurl does: it knows no types at
// compile time, learns every one through server reflection
// (grpc.reflection.v1alpha, `file_containing_symbol`), builds the files it
// gets into its own DescriptorPool, and calls methods with DynamicMessages
// of the resolved types, in JSON, through grpc::GenericStub.
//
// So a test that passes with it shows that grpcurl's `list`, `describe` and
// calls would work: nothing comes from the generated code linked into the
// test.
#ifndef POLICY_REUSE_TESTS_SERVICE_REFLECTION_CLIENT_H_
#define POLICY_REUSE_TESTS_SERVICE_REFLECTION_CLIENT_H_

#include <memory>
#include <string>
#include <vector>

#include "google/protobuf/descriptor.h"
#include "google/protobuf/descriptor_database.h"
#include "grpcpp/grpcpp.h"

namespace policy_reuse::testing {

class ReflectionClient {
 public:
  // `token`, when not empty, is sent as `authorization: Bearer <token>`.
  explicit ReflectionClient(std::shared_ptr<grpc::Channel> channel, std::string token = "");

  // `grpcurl list`: the services the server names.
  grpc::Status ListServices(std::vector<std::string>* services);

  // Asks for the file defining `symbol` (a service, message or enum full
  // name) and adds it and the files it imports to pool(). A reflection
  // error_response becomes its status.
  grpc::Status Resolve(const std::string& symbol);

  // Descriptors built from reflection only; valid after Resolve().
  const google::protobuf::DescriptorPool& pool() const { return pool_; }

  // `grpcurl -d <json> host <service>/<method>` of a unary method: resolves
  // the service, then calls it with a request parsed from `json_request` as
  // the resolved input type; `json_response` is the response as JSON.
  grpc::Status CallUnary(const std::string& method, const std::string& json_request,
                         std::string* json_response);

 private:
  void AddMetadata(grpc::ClientContext* context) const;

  std::shared_ptr<grpc::Channel> channel_;
  std::string token_;
  google::protobuf::SimpleDescriptorDatabase database_;
  google::protobuf::DescriptorPool pool_{&database_};
};

}  // namespace policy_reuse::testing

#endif  // POLICY_REUSE_TESTS_SERVICE_REFLECTION_CLIENT_H_
