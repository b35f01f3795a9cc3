#include "tests/service/reflection_client.h"

#include <condition_variable>
#include <mutex>

#include "google/protobuf/descriptor.pb.h"
#include "google/protobuf/dynamic_message.h"
#include "google/protobuf/util/json_util.h"
#include "grpc/reflection/v1alpha/reflection.grpc.pb.h"
#include "grpcpp/generic/generic_stub.h"

namespace policy_reuse::testing {
namespace {

namespace reflection = ::grpc::reflection::v1alpha;

}  // namespace

ReflectionClient::ReflectionClient(std::shared_ptr<grpc::Channel> channel, std::string token)
    : channel_(std::move(channel)), token_(std::move(token)) {}

void ReflectionClient::AddMetadata(grpc::ClientContext* context) const {
  if (!token_.empty()) context->AddMetadata("authorization", "Bearer " + token_);
  context->set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(10));
}

grpc::Status ReflectionClient::ListServices(std::vector<std::string>* services) {
  auto stub = reflection::ServerReflection::NewStub(channel_);
  grpc::ClientContext context;
  AddMetadata(&context);
  auto stream = stub->ServerReflectionInfo(&context);
  reflection::ServerReflectionRequest request;
  request.set_list_services("");
  reflection::ServerReflectionResponse response;
  const bool exchanged = stream->Write(request) && stream->Read(&response);
  stream->WritesDone();
  grpc::Status status = stream->Finish();
  if (!status.ok()) return status;
  if (!exchanged) return grpc::Status(grpc::StatusCode::UNKNOWN, "no reflection response");
  if (response.has_error_response()) {
    return grpc::Status(static_cast<grpc::StatusCode>(response.error_response().error_code()),
                        response.error_response().error_message());
  }
  for (const auto& s : response.list_services_response().service()) services->push_back(s.name());
  return grpc::Status::OK;
}

grpc::Status ReflectionClient::Resolve(const std::string& symbol) {
  auto stub = reflection::ServerReflection::NewStub(channel_);
  grpc::ClientContext context;
  AddMetadata(&context);
  auto stream = stub->ServerReflectionInfo(&context);
  reflection::ServerReflectionRequest request;
  request.set_file_containing_symbol(symbol);
  reflection::ServerReflectionResponse response;
  const bool exchanged = stream->Write(request) && stream->Read(&response);
  stream->WritesDone();
  grpc::Status status = stream->Finish();
  if (!status.ok()) return status;
  if (!exchanged) return grpc::Status(grpc::StatusCode::UNKNOWN, "no reflection response");
  if (response.has_error_response()) {
    return grpc::Status(static_cast<grpc::StatusCode>(response.error_response().error_code()),
                        response.error_response().error_message());
  }
  for (const std::string& bytes : response.file_descriptor_response().file_descriptor_proto()) {
    google::protobuf::FileDescriptorProto file;
    if (!file.ParseFromString(bytes)) {
      return grpc::Status(grpc::StatusCode::DATA_LOSS, "a file descriptor does not parse");
    }
    google::protobuf::FileDescriptorProto known;
    if (database_.FindFileByName(file.name(), &known)) continue;
    if (!database_.Add(file)) {
      return grpc::Status(grpc::StatusCode::DATA_LOSS, "cannot add " + file.name());
    }
  }
  if (pool_.FindFileContainingSymbol(symbol) == nullptr) {
    return grpc::Status(grpc::StatusCode::NOT_FOUND,
                        "the files reflection returned do not define " + symbol);
  }
  return grpc::Status::OK;
}

grpc::Status ReflectionClient::CallUnary(const std::string& method, const std::string& json_request,
                                         std::string* json_response) {
  const size_t slash = method.find('/');
  if (slash == std::string::npos) {
    return grpc::Status(grpc::StatusCode::INVALID_ARGUMENT, "method is service/method");
  }
  const std::string service_name = method.substr(0, slash);
  if (grpc::Status s = Resolve(service_name); !s.ok()) return s;
  const auto* service = pool_.FindServiceByName(service_name);
  const auto* rpc =
      service == nullptr ? nullptr : service->FindMethodByName(method.substr(slash + 1));
  if (rpc == nullptr) return grpc::Status(grpc::StatusCode::NOT_FOUND, "no method " + method);

  google::protobuf::DynamicMessageFactory factory(&pool_);
  std::unique_ptr<google::protobuf::Message> request(
      factory.GetPrototype(rpc->input_type())->New());
  std::unique_ptr<google::protobuf::Message> response(
      factory.GetPrototype(rpc->output_type())->New());
  if (!google::protobuf::util::JsonStringToMessage(json_request, request.get()).ok()) {
    return grpc::Status(grpc::StatusCode::INVALID_ARGUMENT, "request JSON does not parse");
  }
  const std::string bytes = request->SerializeAsString();
  grpc::Slice slice(bytes);
  grpc::ByteBuffer in(&slice, 1);
  grpc::ByteBuffer out;
  grpc::GenericStub stub(channel_);
  grpc::ClientContext context;
  AddMetadata(&context);
  grpc::Status status;
  std::mutex mu;
  std::condition_variable cv;
  bool done = false;
  stub.UnaryCall(&context, "/" + method, grpc::StubOptions(), &in, &out, [&](grpc::Status s) {
    std::lock_guard<std::mutex> lock(mu);
    status = std::move(s);
    done = true;
    cv.notify_one();
  });
  {
    std::unique_lock<std::mutex> lock(mu);
    cv.wait(lock, [&] { return done; });
  }
  if (!status.ok()) return status;
  std::vector<grpc::Slice> slices;
  if (!out.Dump(&slices).ok()) return grpc::Status(grpc::StatusCode::DATA_LOSS, "bad response");
  std::string data;
  for (const auto& s : slices) data.append(reinterpret_cast<const char*>(s.begin()), s.size());
  if (!response->ParseFromString(data)) {
    return grpc::Status(grpc::StatusCode::DATA_LOSS, "response does not parse as resolved type");
  }
  json_response->clear();
  if (!google::protobuf::util::MessageToJsonString(*response, json_response).ok()) {
    return grpc::Status(grpc::StatusCode::DATA_LOSS, "response does not print as JSON");
  }
  return grpc::Status::OK;
}

}  // namespace policy_reuse::testing
