// The gRPC face of the service: admission (auth, shutdown), status mapping
// and the streams' plumbing. Each handler calls one function of the module
// that owns the operation (library.h for domains and policies, jobs.h for
// jobs, watch_reactor.h for watches) and maps its status with ToGrpc.
#ifndef POLICY_REUSE_SERVER_SERVICE_H_
#define POLICY_REUSE_SERVER_SERVICE_H_

#include <atomic>
#include <string>

#include "policyreuse/v1/policy_reuse.grpc.pb.h"
#include "server/auth.h"
#include "server/executor.h"
#include "server/job_stream.h"
#include "server/jobs.h"
#include "server/library.h"
#include "server/scheduler.h"
#include "server/store.h"
#include "server/watch_reactor.h"
#include "server/watcher_limits.h"

namespace policy_reuse::server {

struct ServiceOptions {
  // When set and enabled, every call must carry a valid bearer token. Not
  // owned; must outlive the service.
  const Authenticator* auth = nullptr;
  LibraryOptions library;
  JobsOptions jobs;
  int max_watchers_per_job = kDefaultMaxWatchersPerJob;
  int max_watchers = kDefaultMaxWatchers;
  // Threads that read events back from the store for watchers.
  int stream_threads = 2;
  // Their nice value, and that of gRPC's threads as they serve watchers:
  // 10 steps below the job workers' (SchedulerOptions::worker_nice), so a
  // job keeps ~9/10 of a core against any number of watchers.
  int stream_nice = 15;
};

// WatchJob and WatchJobBatches run on gRPC's callback API (watch_reactor.h),
// so a watcher holds no thread; the other methods are synchronous.
using PolicyReuseServiceBase = pb::PolicyReuse::WithRawCallbackMethod_WatchJob<
    pb::PolicyReuse::WithRawCallbackMethod_WatchJobBatches<pb::PolicyReuse::Service>>;

class PolicyReuseService final : public PolicyReuseServiceBase {
 public:
  PolicyReuseService(Store& store, Scheduler& scheduler, StreamRegistry& streams,
                     ServiceOptions options)
      : streams_(streams),
        options_(std::move(options)),
        library_(store, options_.library),
        jobs_(store, scheduler, options_.jobs),
        watchers_(options_.max_watchers_per_job, options_.max_watchers),
        watch_context_{store, streams_, executor_, shutting_down_, options_.stream_nice},
        executor_(options_.stream_threads) {}

  // Open WatchJob streams end with UNAVAILABLE (telling the client where to
  // resume), at once also when they wait for a queued job, and new calls
  // are refused.
  void BeginShutdown();

  grpc::Status CreateDomain(grpc::ServerContext*, const pb::CreateDomainRequest*,
                            pb::Domain*) override;
  grpc::Status GetDomain(grpc::ServerContext*, const pb::GetDomainRequest*, pb::Domain*) override;
  grpc::Status ListDomains(grpc::ServerContext*, const pb::ListDomainsRequest*,
                           pb::ListDomainsResponse*) override;
  grpc::Status DeleteDomain(grpc::ServerContext*, const pb::DeleteDomainRequest*,
                            google::protobuf::Empty*) override;

  grpc::Status ImportPolicy(grpc::ServerContext*, grpc::ServerReader<pb::ImportPolicyRequest>*,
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
  grpc::ServerWriteReactor<grpc::ByteBuffer>* WatchJob(grpc::CallbackServerContext*,
                                                       const grpc::ByteBuffer*) override;
  grpc::ServerWriteReactor<grpc::ByteBuffer>* WatchJobBatches(grpc::CallbackServerContext*,
                                                              const grpc::ByteBuffer*) override;

 private:
  // OK when the call may proceed: authorized and not shutting down.
  grpc::Status Admit(const grpc::ServerContextBase* context) const;
  template <typename Request>
  grpc::ServerWriteReactor<grpc::ByteBuffer>* Watch(grpc::CallbackServerContext* context,
                                                    const grpc::ByteBuffer* request,
                                                    WatchForm form);

  StreamRegistry& streams_;
  const ServiceOptions options_;
  Library library_;
  Jobs jobs_;
  WatcherLimits watchers_;
  std::atomic<bool> shutting_down_{false};
  WatchContext watch_context_;
  Executor executor_;  // Last: its tasks use the members above until it joins.
};

// absl::Status to grpc::Status, keeping the code and the message.
grpc::Status ToGrpc(const absl::Status& status);

}  // namespace policy_reuse::server

#endif  // POLICY_REUSE_SERVER_SERVICE_H_
