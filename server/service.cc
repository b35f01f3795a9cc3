#include "server/service.h"

#include "absl/strings/str_cat.h"

namespace policy_reuse::server {
namespace {

// A handler's end: the module's status, mapped, and on success its message.
template <typename T>
grpc::Status Reply(absl::StatusOr<T> result, T* response) {
  if (!result.ok()) return ToGrpc(result.status());
  *response = *std::move(result);
  return grpc::Status::OK;
}

}  // namespace

grpc::Status ToGrpc(const absl::Status& status) {
  if (status.ok()) return grpc::Status::OK;
  return grpc::Status(static_cast<grpc::StatusCode>(status.code()), std::string(status.message()));
}

grpc::Status PolicyReuseService::Admit(const grpc::ServerContextBase* context) const {
  if (shutting_down_.load()) {
    return grpc::Status(grpc::StatusCode::UNAVAILABLE, "the server is shutting down");
  }
  if (options_.auth == nullptr) return grpc::Status::OK;
  return options_.auth->Check(*context);
}

void PolicyReuseService::BeginShutdown() {
  shutting_down_ = true;
  streams_.WakeAll();
}

// --- Domains ---

grpc::Status PolicyReuseService::CreateDomain(grpc::ServerContext* context,
                                              const pb::CreateDomainRequest* request,
                                              pb::Domain* response) {
  if (auto s = Admit(context); !s.ok()) return s;
  return Reply(library_.CreateDomain(*request), response);
}

grpc::Status PolicyReuseService::GetDomain(grpc::ServerContext* context,
                                           const pb::GetDomainRequest* request,
                                           pb::Domain* response) {
  if (auto s = Admit(context); !s.ok()) return s;
  return Reply(library_.GetDomain(*request), response);
}

grpc::Status PolicyReuseService::ListDomains(grpc::ServerContext* context,
                                             const pb::ListDomainsRequest* request,
                                             pb::ListDomainsResponse* response) {
  if (auto s = Admit(context); !s.ok()) return s;
  return Reply(library_.ListDomains(*request), response);
}

grpc::Status PolicyReuseService::DeleteDomain(grpc::ServerContext* context,
                                              const pb::DeleteDomainRequest* request,
                                              google::protobuf::Empty*) {
  if (auto s = Admit(context); !s.ok()) return s;
  return ToGrpc(library_.DeleteDomain(*request));
}

// --- Policies ---

grpc::Status PolicyReuseService::ImportPolicy(grpc::ServerContext* context,
                                              grpc::ServerReader<pb::ImportPolicyRequest>* reader,
                                              pb::Policy* response) {
  if (auto s = Admit(context); !s.ok()) return s;
  auto import = library_.BeginImport();
  if (!import.ok()) return ToGrpc(import.status());
  for (pb::ImportPolicyRequest message; reader->Read(&message);) {
    if (auto s = (*import)->Add(message); !s.ok()) return ToGrpc(s);
  }
  return Reply(library_.FinishImport(**import), response);
}

grpc::Status PolicyReuseService::GetPolicy(grpc::ServerContext* context,
                                           const pb::GetPolicyRequest* request,
                                           pb::Policy* response) {
  if (auto s = Admit(context); !s.ok()) return s;
  return Reply(library_.GetPolicy(*request), response);
}

grpc::Status PolicyReuseService::ListPolicies(grpc::ServerContext* context,
                                              const pb::ListPoliciesRequest* request,
                                              pb::ListPoliciesResponse* response) {
  if (auto s = Admit(context); !s.ok()) return s;
  return Reply(library_.ListPolicies(*request), response);
}

grpc::Status PolicyReuseService::DeletePolicy(grpc::ServerContext* context,
                                              const pb::DeletePolicyRequest* request,
                                              google::protobuf::Empty*) {
  if (auto s = Admit(context); !s.ok()) return s;
  return ToGrpc(library_.DeletePolicy(*request));
}

grpc::Status PolicyReuseService::ExportPolicy(
    grpc::ServerContext* context, const pb::ExportPolicyRequest* request,
    grpc::ServerWriter<pb::ExportPolicyResponse>* writer) {
  if (auto s = Admit(context); !s.ok()) return s;
  return ToGrpc(library_.ExportPolicy(*request, [writer](const pb::ExportPolicyResponse& message) {
    return writer->Write(message);
  }));
}

// --- Jobs ---

grpc::Status PolicyReuseService::SubmitTask(grpc::ServerContext* context,
                                            const pb::SubmitTaskRequest* request,
                                            pb::Job* response) {
  if (auto s = Admit(context); !s.ok()) return s;
  return Reply(jobs_.SubmitTask(*request), response);
}

grpc::Status PolicyReuseService::GetJob(grpc::ServerContext* context,
                                        const pb::GetJobRequest* request, pb::Job* response) {
  if (auto s = Admit(context); !s.ok()) return s;
  return Reply(jobs_.GetJob(*request), response);
}

grpc::Status PolicyReuseService::ListJobs(grpc::ServerContext* context,
                                          const pb::ListJobsRequest* request,
                                          pb::ListJobsResponse* response) {
  if (auto s = Admit(context); !s.ok()) return s;
  return Reply(jobs_.ListJobs(*request), response);
}

grpc::Status PolicyReuseService::CancelJob(grpc::ServerContext* context,
                                           const pb::CancelJobRequest* request, pb::Job* response) {
  if (auto s = Admit(context); !s.ok()) return s;
  return Reply(jobs_.CancelJob(*request), response);
}

grpc::Status PolicyReuseService::DeleteJob(grpc::ServerContext* context,
                                           const pb::DeleteJobRequest* request,
                                           google::protobuf::Empty*) {
  if (auto s = Admit(context); !s.ok()) return s;
  return ToGrpc(jobs_.DeleteJob(*request));
}

// The watches take their request raw (so that a malformed one still gets a
// reactor to refuse it with) and parse it here.
template <typename Request>
grpc::ServerWriteReactor<grpc::ByteBuffer>* PolicyReuseService::Watch(
    grpc::CallbackServerContext* context, const grpc::ByteBuffer* raw, WatchForm form) {
  if (auto s = Admit(context); !s.ok()) return RefuseWatch(s);
  Request request;
  grpc::ByteBuffer copy(*raw);  // Shares the bytes; Deserialize consumes it.
  if (!grpc::SerializationTraits<Request>::Deserialize(&copy, &request).ok()) {
    return RefuseWatch(grpc::Status(
        grpc::StatusCode::INVALID_ARGUMENT,
        absl::StrCat("the request does not parse as ", Request::descriptor()->full_name(),
                     " (are its strings valid UTF-8?)")));
  }
  auto target = Jobs::ResolveWatch(request);
  if (!target.ok()) return RefuseWatch(ToGrpc(target.status()));
  WatcherLimits::Slot slot;
  if (auto s = watchers_.Acquire(target->job_id, &slot); !s.ok()) return RefuseWatch(ToGrpc(s));
  return StartWatch(watch_context_, target->job_id, target->after_sequence, form, WatchOptions{},
                    std::move(slot));
}

grpc::ServerWriteReactor<grpc::ByteBuffer>* PolicyReuseService::WatchJob(
    grpc::CallbackServerContext* context, const grpc::ByteBuffer* request) {
  return Watch<pb::WatchJobRequest>(context, request, WatchForm::kOneEventPerMessage);
}

grpc::ServerWriteReactor<grpc::ByteBuffer>* PolicyReuseService::WatchJobBatches(
    grpc::CallbackServerContext* context, const grpc::ByteBuffer* request) {
  return Watch<pb::WatchJobBatchesRequest>(context, request, WatchForm::kBatches);
}

}  // namespace policy_reuse::server
