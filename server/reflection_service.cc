#include "server/reflection_service.h"

#include <optional>
#include <set>

#include "absl/strings/str_cat.h"
#include "google/protobuf/descriptor.h"
#include "google/protobuf/descriptor.pb.h"
#include "server/quote.h"

namespace policy_reuse::server {
namespace {

using google::protobuf::Descriptor;
using google::protobuf::DescriptorPool;
using google::protobuf::FieldDescriptor;
using google::protobuf::FileDescriptor;

// Adds `file` and, transitively, the files it imports, each once.
template <typename Response>
void AddFile(const FileDescriptor* file, std::set<std::string>* seen, Response* response) {
  if (!seen->insert(file->name()).second) return;
  google::protobuf::FileDescriptorProto proto;
  file->CopyTo(&proto);
  proto.SerializeToString(
      response->mutable_file_descriptor_response()->add_file_descriptor_proto());
  for (int i = 0; i < file->dependency_count(); ++i) AddFile(file->dependency(i), seen, response);
}

// One request's answer, or the status to put in its error_response.
template <typename Request, typename Response>
grpc::Status Answer(const ReflectionOptions& options, const Request& request, Response* response) {
  const DescriptorPool* pool = DescriptorPool::generated_pool();
  std::set<std::string> seen;
  switch (request.message_request_case()) {
    case Request::kFileByFilename: {
      const FileDescriptor* file = pool->FindFileByName(request.file_by_filename());
      if (file == nullptr) {
        return grpc::Status(grpc::StatusCode::NOT_FOUND,
                            absl::StrCat("file ", Quote(request.file_by_filename()), " not found"));
      }
      AddFile(file, &seen, response);
      return grpc::Status::OK;
    }
    case Request::kFileContainingSymbol: {
      const FileDescriptor* file = pool->FindFileContainingSymbol(request.file_containing_symbol());
      if (file == nullptr) {
        return grpc::Status(
            grpc::StatusCode::NOT_FOUND,
            absl::StrCat("symbol ", Quote(request.file_containing_symbol()), " not found"));
      }
      AddFile(file, &seen, response);
      return grpc::Status::OK;
    }
    case Request::kFileContainingExtension: {
      const auto& ext = request.file_containing_extension();
      const Descriptor* type = pool->FindMessageTypeByName(ext.containing_type());
      const FieldDescriptor* field =
          type == nullptr ? nullptr : pool->FindExtensionByNumber(type, ext.extension_number());
      if (field == nullptr) {
        return grpc::Status(grpc::StatusCode::NOT_FOUND,
                            absl::StrCat("extension ", ext.extension_number(), " of ",
                                         Quote(ext.containing_type()), " not found"));
      }
      AddFile(field->file(), &seen, response);
      return grpc::Status::OK;
    }
    case Request::kAllExtensionNumbersOfType: {
      const Descriptor* type = pool->FindMessageTypeByName(request.all_extension_numbers_of_type());
      if (type == nullptr) {
        return grpc::Status(
            grpc::StatusCode::NOT_FOUND,
            absl::StrCat("type ", Quote(request.all_extension_numbers_of_type()), " not found"));
      }
      std::vector<const FieldDescriptor*> extensions;
      pool->FindAllExtensions(type, &extensions);
      auto* out = response->mutable_all_extension_numbers_response();
      out->set_base_type_name(type->full_name());
      for (const FieldDescriptor* e : extensions) out->add_extension_number(e->number());
      return grpc::Status::OK;
    }
    case Request::kListServices:
      for (const std::string& name : options.services) {
        response->mutable_list_services_response()->add_service()->set_name(name);
      }
      return grpc::Status::OK;
    default:
      return grpc::Status(grpc::StatusCode::UNIMPLEMENTED, "unknown reflection request");
  }
}

template <typename Request, typename Response>
grpc::Status Serve(const ReflectionOptions& options, grpc::ServerContext* context,
                   grpc::ServerReaderWriter<Response, Request>* stream) {
  if (options.auth != nullptr) {
    if (grpc::Status s = options.auth->Check(*context); !s.ok()) return s;
  }
  std::optional<IdleStreams::Registration> registration;
  if (options.idle_streams != nullptr) {
    registration.emplace(options.idle_streams, context);
    if (!registration->ok()) {
      return grpc::Status(grpc::StatusCode::UNAVAILABLE, "the server is shutting down");
    }
  }
  Request request;
  while (stream->Read(&request)) {
    Response response;
    const grpc::Status s = Answer(options, request, &response);
    if (!s.ok()) {
      response.Clear();
      response.mutable_error_response()->set_error_code(s.error_code());
      response.mutable_error_response()->set_error_message(s.error_message());
    }
    response.set_valid_host(request.host());
    *response.mutable_original_request() = request;
    if (!stream->Write(response)) break;
  }
  return grpc::Status::OK;
}

}  // namespace

grpc::Status ReflectionV1Service::ServerReflectionInfo(
    grpc::ServerContext* context,
    grpc::ServerReaderWriter<grpc::reflection::v1::ServerReflectionResponse,
                             grpc::reflection::v1::ServerReflectionRequest>* stream) {
  return Serve(options_, context, stream);
}

grpc::Status ReflectionV1AlphaService::ServerReflectionInfo(
    grpc::ServerContext* context,
    grpc::ServerReaderWriter<grpc::reflection::v1alpha::ServerReflectionResponse,
                             grpc::reflection::v1alpha::ServerReflectionRequest>* stream) {
  return Serve(options_, context, stream);
}

}  // namespace policy_reuse::server
