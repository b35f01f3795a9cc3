// The gRPC face of the service: request validation, status mapping and
// streaming, over the store and the scheduler.
#ifndef POLICY_REUSE_SERVER_SERVICE_H_
#define POLICY_REUSE_SERVER_SERVICE_H_

#include <atomic>
#include <string>

#include "policyreuse/v1/policy_reuse.grpc.pb.h"
#include "server/job_stream.h"
#include "server/scheduler.h"
#include "server/store.h"

namespace policy_reuse::server {

struct ServiceOptions {
  // When set, every call must carry `authorization: Bearer <token>`.
  std::string auth_token;
  // GetPolicy refuses the FULL view above this many Q values (use
  // ExportPolicy, which streams).
  int max_inline_values = 262144;
};

class PolicyReuseService final : public pb::PolicyReuse::Service {
 public:
  PolicyReuseService(Store& store, Scheduler& scheduler, StreamRegistry& streams,
                     ServiceOptions options)
      : store_(store), scheduler_(scheduler), streams_(streams), options_(std::move(options)) {}

  // Open WatchJob streams end with UNAVAILABLE (telling the client where to
  // resume) and new calls are refused.
  void BeginShutdown() { shutting_down_ = true; }

  grpc::Status CreateDomain(grpc::ServerContext*, const pb::CreateDomainRequest*,
                            pb::Domain*) override;
  grpc::Status GetDomain(grpc::ServerContext*, const pb::GetDomainRequest*, pb::Domain*) override;
  grpc::Status ListDomains(grpc::ServerContext*, const pb::ListDomainsRequest*,
                           pb::ListDomainsResponse*) override;
  grpc::Status DeleteDomain(grpc::ServerContext*, const pb::DeleteDomainRequest*,
                            google::protobuf::Empty*) override;

  grpc::Status ImportPolicy(grpc::ServerContext*, const pb::ImportPolicyRequest*,
                            pb::Policy*) override;
  grpc::Status GetPolicy(grpc::ServerContext*, const pb::GetPolicyRequest*, pb::Policy*) override;
  grpc::Status ListPolicies(grpc::ServerContext*, const pb::ListPoliciesRequest*,
                            pb::ListPoliciesResponse*) override;
  grpc::Status DeletePolicy(grpc::ServerContext*, const pb::DeletePolicyRequest*,
                            google::protobuf::Empty*) override;
  grpc::Status ExportPolicy(grpc::ServerContext*, const pb::ExportPolicyRequest*,
                            grpc::ServerWriter<pb::ExportPolicyResponse>*) override;

  grpc::Status SubmitTask(grpc::ServerContext*, const pb::SubmitTaskRequest*, pb::Job*) override;
  grpc::Status GetJob(grpc::ServerContext*, const pb::GetJobRequest*, pb::Job*) override;
  grpc::Status ListJobs(grpc::ServerContext*, const pb::ListJobsRequest*,
                        pb::ListJobsResponse*) override;
  grpc::Status CancelJob(grpc::ServerContext*, const pb::CancelJobRequest*, pb::Job*) override;
  grpc::Status DeleteJob(grpc::ServerContext*, const pb::DeleteJobRequest*,
                         google::protobuf::Empty*) override;
  grpc::Status WatchJob(grpc::ServerContext*, const pb::WatchJobRequest*,
                        grpc::ServerWriter<pb::JobEvent>*) override;

 private:
  // OK when the call may proceed: authorized and not shutting down.
  grpc::Status Admit(grpc::ServerContext* context) const;

  Store& store_;
  Scheduler& scheduler_;
  StreamRegistry& streams_;
  const ServiceOptions options_;
  std::atomic<bool> shutting_down_{false};
};

// absl::Status to grpc::Status, keeping the code and the message.
grpc::Status ToGrpc(const absl::Status& status);

}  // namespace policy_reuse::server

#endif  // POLICY_REUSE_SERVER_SERVICE_H_
