#include "server/parse_error_interceptor.h"

#include <string>

#include "absl/strings/str_cat.h"
#include "google/protobuf/descriptor.h"

namespace policy_reuse::server {
namespace {

using grpc::experimental::InterceptionHookPoints;

// "/policyreuse.v1.PolicyReuse/GetJob" -> "policyreuse.v1.GetJobRequest".
std::string RequestTypeOf(const char* method) {
  std::string path = method == nullptr ? "" : method;
  const size_t slash = path.rfind('/');
  if (path.size() < 2 || slash == std::string::npos || slash == 0) return "request";
  const auto* service = google::protobuf::DescriptorPool::generated_pool()->FindServiceByName(
      path.substr(1, slash - 1));
  const auto* rpc =
      service == nullptr ? nullptr : service->FindMethodByName(path.substr(slash + 1));
  return rpc == nullptr ? "request" : rpc->input_type()->full_name();
}

class ParseErrorInterceptor final : public grpc::experimental::Interceptor {
 public:
  explicit ParseErrorInterceptor(const char* method) : method_(method) {}

  void Intercept(grpc::experimental::InterceptorBatchMethods* methods) override {
    if (methods->QueryInterceptionHookPoint(InterceptionHookPoints::PRE_SEND_STATUS)) {
      const grpc::Status status = methods->GetSendStatus();
      // Every status of our handlers has a message; this one is gRPC's.
      if (status.error_code() == grpc::StatusCode::INTERNAL && status.error_message().empty()) {
        methods->ModifySendStatus(grpc::Status(
            grpc::StatusCode::INVALID_ARGUMENT,
            absl::StrCat("the request is not a valid ", RequestTypeOf(method_),
                         " message; most likely a string field holds bytes that are not UTF-8, "
                         "which proto3 forbids (send such data as bytes)")));
      }
    }
    methods->Proceed();
  }

 private:
  const char* method_;
};

}  // namespace

grpc::experimental::Interceptor* ParseErrorInterceptorFactory::CreateServerInterceptor(
    grpc::experimental::ServerRpcInfo* info) {
  return new ParseErrorInterceptor(info->method());
}

}  // namespace policy_reuse::server
