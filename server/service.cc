#include "server/service.h"

#include <algorithm>

#include "absl/random/random.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/time/clock.h"
#include "common/environment.h"
#include "common/evaluation.h"
#include "common/grid_map.h"
#include "common/policy_codec.h"
#include "google/protobuf/io/coded_stream.h"
#include "google/protobuf/io/zero_copy_stream_impl_lite.h"
#include "server/events.h"
#include "server/job_runner.h"
#include "server/names.h"
#include "server/paging.h"
#include "server/validation.h"

namespace policy_reuse::server {
namespace {

// Largest accepted map text: a 1024x1024 map with line breaks.
constexpr size_t kMaxMapBytes = 1025 * 1024 + 16;
// Store rows read per query when filling a list page: a few maximal
// domains, or many small policies and jobs.
constexpr int kDomainChunk = 4;
constexpr int kItemChunk = 50;

std::string IdOf(const std::string& name) { return name.substr(name.find('/') + 1); }

absl::Status WithField(absl::string_view field, const absl::Status& s) {
  if (s.ok()) return s;
  return absl::Status(s.code(), absl::StrCat(field, ": ", s.message()));
}

// Fills greedy_actions and the Q table of the FULL view.
// Bytes that are equal for equal messages (map order included), to tell a
// retried request from a different one.
std::string DeterministicBytes(const google::protobuf::Message& message) {
  std::string out;
  google::protobuf::io::StringOutputStream stream(&out);
  google::protobuf::io::CodedOutputStream coded(&stream);
  coded.SetSerializationDeterministic(true);
  message.SerializeToCodedStream(&coded);
  coded.Trim();
  return out;
}

void FillFullView(const QTable& q, pb::Policy* policy) {
  static constexpr char kLetters[] = {'N', 'E', 'S', 'W'};
  pb::QTable* table = policy->mutable_q_table();
  table->set_num_states(q.num_states());
  table->mutable_values()->Assign(q.values().begin(), q.values().end());
  std::string greedy;
  for (const Action a : q.GreedyActions()) greedy.push_back(kLetters[a]);
  policy->set_greedy_actions(std::move(greedy));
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

size_t PolicyReuseService::PageBudget() const {
  // Room for the response's other fields and framing: half the limit, at
  // most 64 KiB.
  const size_t limit = static_cast<size_t>(std::max(options_.max_message_bytes, 1));
  return std::min(kDefaultPageBudgetBytes, limit - std::min(limit / 2, size_t{64} << 10));
}

// --- Domains ---

grpc::Status PolicyReuseService::CreateDomain(grpc::ServerContext* context,
                                              const pb::CreateDomainRequest* request,
                                              pb::Domain* response) {
  if (auto s = Admit(context); !s.ok()) return s;
  if (auto s = ValidateId("domain_id", request->domain_id()); !s.ok()) return ToGrpc(s);
  const std::string& text = request->domain().map_text();
  if (text.size() > kMaxMapBytes) {
    return ToGrpc(absl::InvalidArgumentError(
        absl::StrCat("domain.map_text is ", text.size(), " bytes; at most ", kMaxMapBytes)));
  }
  auto map = GridMap::Parse(text);
  if (!map.ok()) return ToGrpc(WithField("domain.map_text", map.status()));
  if (map->free_cells().size() < 2) {
    return ToGrpc(absl::InvalidArgumentError(
        absl::StrCat("domain.map_text has ", map->free_cells().size(),
                     " free cell(s); a task needs a goal and a start cell, so at least 2")));
  }
  pb::Domain domain;
  domain.set_name(DomainName(request->domain_id()));
  domain.set_map_text(map->ToText());
  domain.set_width(map->width());
  domain.set_height(map->height());
  domain.set_num_states(map->num_cells());
  *domain.mutable_create_time() = Now();
  if (auto s = store_.CreateDomain(domain); !s.ok()) return ToGrpc(s);
  *response = std::move(domain);
  return grpc::Status::OK;
}

grpc::Status PolicyReuseService::GetDomain(grpc::ServerContext* context,
                                           const pb::GetDomainRequest* request,
                                           pb::Domain* response) {
  if (auto s = Admit(context); !s.ok()) return s;
  auto id = ParseDomainName("name", request->name());
  if (!id.ok()) return ToGrpc(id.status());
  auto domain = store_.GetDomain(*id);
  if (!domain.ok()) return ToGrpc(domain.status());
  *response = *std::move(domain);
  return grpc::Status::OK;
}

grpc::Status PolicyReuseService::ListDomains(grpc::ServerContext* context,
                                             const pb::ListDomainsRequest* request,
                                             pb::ListDomainsResponse* response) {
  if (auto s = Admit(context); !s.ok()) return s;
  auto size = PageSize(request->page_size());
  if (!size.ok()) return ToGrpc(size.status());
  auto after = DecodePageToken("domains", "", request->page_token());
  if (!after.ok()) return ToGrpc(after.status());
  auto page = FetchBoundedPage<pb::Domain>(
      *size, *after, PageBudget(), kDomainChunk,
      [&](int n, const std::string& from) { return store_.ListDomains(n, from); },
      [](const pb::Domain& d) { return IdOf(d.name()); });
  if (!page.ok()) return ToGrpc(page.status());
  for (auto& d : page->items) *response->add_domains() = std::move(d);
  response->set_next_page_token(EncodePageToken("domains", "", page->next_key));
  return grpc::Status::OK;
}

grpc::Status PolicyReuseService::DeleteDomain(grpc::ServerContext* context,
                                              const pb::DeleteDomainRequest* request,
                                              google::protobuf::Empty*) {
  if (auto s = Admit(context); !s.ok()) return s;
  auto id = ParseDomainName("name", request->name());
  if (!id.ok()) return ToGrpc(id.status());
  return ToGrpc(store_.DeleteDomain(*id));
}

// --- Policies ---

grpc::Status PolicyReuseService::ImportPolicy(grpc::ServerContext* context,
                                              grpc::ServerReader<pb::ImportPolicyRequest>* reader,
                                              pb::Policy* response) {
  if (auto s = Admit(context); !s.ok()) return s;
  const UploadSlot slot(open_imports_, options_.max_concurrent_imports);
  if (!slot.ok()) {
    return ToGrpc(absl::ResourceExhaustedError(
        absl::StrCat("more than ", options_.max_concurrent_imports,
                     " ImportPolicy streams at once (the server's --max_concurrent_imports); "
                     "retry when one has ended")));
  }
  PolicyUpload upload(options_.max_import_bytes);
  for (pb::ImportPolicyRequest message; reader->Read(&message);) {
    if (auto s = upload.Add(message); !s.ok()) return ToGrpc(s);
  }
  if (auto s = upload.Finish(); !s.ok()) return ToGrpc(s);
  const pb::Policy& in = upload.policy();
  std::string policy_id = upload.policy_id();
  if (policy_id.empty()) {
    absl::BitGen gen;
    policy_id = absl::StrFormat("p-%012x", absl::Uniform<uint64_t>(gen) & 0xffffffffffffULL);
  } else if (auto s = ValidateId("policy_id", policy_id); !s.ok()) {
    return ToGrpc(s);
  }
  auto domain_id = ParseDomainName("policy.domain", in.domain());
  if (!domain_id.ok()) return ToGrpc(domain_id.status());
  auto domain = store_.GetDomain(*domain_id);
  if (!domain.ok()) return ToGrpc(WithField("policy.domain", domain.status()));
  auto map = GridMap::Parse(domain->map_text());
  if (!map.ok()) return ToGrpc(absl::DataLossError("stored map is invalid"));
  auto task = TaskFromProto("policy.task", in.task(), *map);
  if (!task.ok()) return ToGrpc(task.status());
  if (in.display_name().size() > 256) {
    return ToGrpc(absl::InvalidArgumentError("policy.display_name is longer than 256 bytes"));
  }
  if (auto s = ValidateLabels("policy.labels", in.labels()); !s.ok()) return ToGrpc(s);
  auto q = upload.TakeTable(map->num_cells());
  if (!q.ok()) return ToGrpc(q.status());

  // The measured gain is a greedy test on the policy's own task, seeded so
  // that importing the same table twice measures the same gain.
  auto env = Environment::Create(*map, *task);
  if (!env.ok()) return ToGrpc(env.status());
  Rng rng = MakeRng(0, 0);
  const GreedyTest test = TestGreedy(*env, *q, LearningParams{}, kPolicyTestTrials, rng);

  pb::Policy policy;
  policy.set_name(PolicyName(policy_id));
  policy.set_domain(in.domain());
  *policy.mutable_task() = in.task();
  policy.set_display_name(in.display_name());
  *policy.mutable_labels() = in.labels();
  policy.set_measured_gain(test.mean_gain);
  policy.set_num_states(q->num_states());
  const std::string bytes = EncodeQTableBinary(*q);
  policy.set_checksum(QTableChecksum(bytes));
  *policy.mutable_create_time() = Now();
  if (auto s = store_.InsertPolicy(policy, bytes); !s.ok()) return ToGrpc(s);
  *response = std::move(policy);
  return grpc::Status::OK;
}

grpc::Status PolicyReuseService::GetPolicy(grpc::ServerContext* context,
                                           const pb::GetPolicyRequest* request,
                                           pb::Policy* response) {
  if (auto s = Admit(context); !s.ok()) return s;
  auto id = ParsePolicyName("name", request->name());
  if (!id.ok()) return ToGrpc(id.status());
  if (!pb::PolicyView_IsValid(request->view())) {
    return ToGrpc(absl::InvalidArgumentError(
        absl::StrCat("view is ", request->view(),
                     "; expected POLICY_VIEW_UNSPECIFIED, POLICY_VIEW_BASIC or POLICY_VIEW_FULL")));
  }
  auto policy = store_.GetPolicy(*id);
  if (!policy.ok()) return ToGrpc(policy.status());
  if (request->view() == pb::POLICY_VIEW_FULL) {
    if (static_cast<int64_t>(policy->num_states()) * kNumActions > options_.max_inline_values) {
      return ToGrpc(absl::FailedPreconditionError(absl::StrCat(
          policy->name(), " has ", policy->num_states(),
          " states, too many for the POLICY_VIEW_FULL view; use ExportPolicy, which streams")));
    }
    auto bytes = store_.GetPolicyTable(*id);
    if (!bytes.ok()) return ToGrpc(bytes.status());
    auto q = DecodeQTableBinary(*bytes);
    if (!q.ok()) return ToGrpc(absl::DataLossError(q.status().message()));
    FillFullView(*q, &*policy);
    // Also below a smaller --max_message_bytes: a clear error instead of
    // gRPC's "Sent message larger than max".
    if (policy->ByteSizeLong() > static_cast<size_t>(options_.max_message_bytes)) {
      return ToGrpc(absl::FailedPreconditionError(
          absl::StrCat(policy->name(), " in the POLICY_VIEW_FULL view is ", policy->ByteSizeLong(),
                       " bytes, more than the server's --max_message_bytes (",
                       options_.max_message_bytes, "); use ExportPolicy, which streams")));
    }
  }
  *response = *std::move(policy);
  return grpc::Status::OK;
}

grpc::Status PolicyReuseService::ListPolicies(grpc::ServerContext* context,
                                              const pb::ListPoliciesRequest* request,
                                              pb::ListPoliciesResponse* response) {
  if (auto s = Admit(context); !s.ok()) return s;
  auto size = PageSize(request->page_size());
  if (!size.ok()) return ToGrpc(size.status());
  PolicyFilter filter;
  if (!request->domain().empty()) {
    auto id = ParseDomainName("domain", request->domain());
    if (!id.ok()) return ToGrpc(id.status());
    filter.domain_id = *id;
  }
  if (request->has_task() && request->task().goals_size() > 0) {
    if (auto s = CheckGoalCount("task", request->task(), options_.job_limits.max_goals); !s.ok())
      return ToGrpc(s);
    filter.goals_key = GoalsKey(request->task());
  }
  if (auto s = ValidateLabels("labels", request->labels()); !s.ok()) return ToGrpc(s);
  filter.labels.insert(request->labels().begin(), request->labels().end());
  // The token is bound to the filter: domain, goal set and labels (sorted,
  // by the map), each length-prefixed so no two filters share a text.
  std::string filter_text;
  for (const std::string* part : {&filter.domain_id, &filter.goals_key})
    absl::StrAppend(&filter_text, part->size(), ":", *part);
  for (const auto& [k, v] : filter.labels)
    absl::StrAppend(&filter_text, k.size(), ":", k, v.size(), ":", v);
  auto after = DecodePageToken("policies", filter_text, request->page_token());
  if (!after.ok()) return ToGrpc(after.status());
  auto page = FetchBoundedPage<pb::Policy>(
      *size, *after, PageBudget(), kItemChunk,
      [&](int n, const std::string& from) { return store_.ListPolicies(filter, n, from); },
      [](const pb::Policy& p) { return IdOf(p.name()); });
  if (!page.ok()) return ToGrpc(page.status());
  for (auto& p : page->items) *response->add_policies() = std::move(p);
  response->set_next_page_token(EncodePageToken("policies", filter_text, page->next_key));
  return grpc::Status::OK;
}

grpc::Status PolicyReuseService::DeletePolicy(grpc::ServerContext* context,
                                              const pb::DeletePolicyRequest* request,
                                              google::protobuf::Empty*) {
  if (auto s = Admit(context); !s.ok()) return s;
  auto id = ParsePolicyName("name", request->name());
  if (!id.ok()) return ToGrpc(id.status());
  return ToGrpc(store_.DeletePolicy(*id));
}

grpc::Status PolicyReuseService::ExportPolicy(
    grpc::ServerContext* context, const pb::ExportPolicyRequest* request,
    grpc::ServerWriter<pb::ExportPolicyResponse>* writer) {
  if (auto s = Admit(context); !s.ok()) return s;
  auto id = ParsePolicyName("name", request->name());
  if (!id.ok()) return ToGrpc(id.status());
  if (request->format() != pb::EXPORT_FORMAT_UNSPECIFIED &&
      request->format() != pb::EXPORT_FORMAT_BINARY &&
      request->format() != pb::EXPORT_FORMAT_JSON) {
    return ToGrpc(absl::InvalidArgumentError("format is not a known ExportFormat"));
  }
  auto policy = store_.GetPolicy(*id);
  if (!policy.ok()) return ToGrpc(policy.status());
  auto bytes = store_.GetPolicyTable(*id);
  if (!bytes.ok()) return ToGrpc(bytes.status());
  std::string data = *std::move(bytes);
  if (request->format() == pb::EXPORT_FORMAT_JSON) {
    auto q = DecodeQTableBinary(data);
    if (!q.ok()) return ToGrpc(absl::DataLossError(q.status().message()));
    data = EncodeQTableJson(*q);
  }
  // Chunks of 64 KiB, or less when --max_message_bytes is smaller: the
  // first message also carries the metadata, and every message some framing.
  const size_t limit = static_cast<size_t>(std::max(options_.max_message_bytes, 1));
  const size_t overhead = policy->ByteSizeLong() + 64;
  const size_t kChunk = std::max<size_t>(
      std::min<size_t>(size_t{64} << 10, limit > overhead ? limit - overhead : 0), 256);
  size_t offset = 0;
  do {
    pb::ExportPolicyResponse chunk;
    if (offset == 0) *chunk.mutable_policy() = *policy;
    const size_t n = std::min(kChunk, data.size() - offset);
    chunk.set_data(data.substr(offset, n));
    offset += n;
    if (!writer->Write(chunk)) return grpc::Status(grpc::StatusCode::CANCELLED, "client went away");
  } while (offset < data.size());
  return grpc::Status::OK;
}

// --- Jobs ---

grpc::Status PolicyReuseService::SubmitTask(grpc::ServerContext* context,
                                            const pb::SubmitTaskRequest* request,
                                            pb::Job* response) {
  if (auto s = Admit(context); !s.ok()) return s;
  if (!request->has_spec()) return ToGrpc(absl::InvalidArgumentError("spec is required"));
  if (request->request_id().size() > 128) {
    return ToGrpc(absl::InvalidArgumentError("request_id is longer than 128 bytes"));
  }
  // A retry gets the job its first try made, before anything that could
  // refuse it now (validation against today's library, the queue limit).
  const std::string fingerprint = DeterministicBytes(request->spec());
  if (!request->request_id().empty()) {
    auto earlier = store_.FindJobByRequestId(request->request_id(), fingerprint);
    if (earlier.ok() || !absl::IsNotFound(earlier.status())) {
      if (!earlier.ok()) return ToGrpc(earlier.status());
      *response = *std::move(earlier);
      return grpc::Status::OK;
    }
  }
  auto spec = NormalizeJobSpec(request->spec(), store_, options_.job_limits);
  if (!spec.ok()) return ToGrpc(spec.status());
  std::vector<std::string> warnings;
  if (!request->spec().from_scratch() && spec->from_scratch()) {
    warnings.push_back(absl::StrCat("the library has no policy of ", spec->domain(),
                                    " to reuse, so the task is learned from scratch"));
  }
  auto job = scheduler_.Submit(*spec, request->request_id(), fingerprint, warnings);
  if (!job.ok()) return ToGrpc(job.status());
  *response = *std::move(job);
  return grpc::Status::OK;
}

grpc::Status PolicyReuseService::GetJob(grpc::ServerContext* context,
                                        const pb::GetJobRequest* request, pb::Job* response) {
  if (auto s = Admit(context); !s.ok()) return s;
  auto id = ParseJobName("name", request->name());
  if (!id.ok()) return ToGrpc(id.status());
  auto job = store_.GetJob(*id);
  if (!job.ok()) return ToGrpc(job.status());
  *response = *std::move(job);
  return grpc::Status::OK;
}

grpc::Status PolicyReuseService::ListJobs(grpc::ServerContext* context,
                                          const pb::ListJobsRequest* request,
                                          pb::ListJobsResponse* response) {
  if (auto s = Admit(context); !s.ok()) return s;
  auto size = PageSize(request->page_size());
  if (!size.ok()) return ToGrpc(size.status());
  if (!pb::JobState_IsValid(request->state())) {
    return ToGrpc(absl::InvalidArgumentError("state is not a known JobState"));
  }
  const std::string filter_text = absl::StrCat(request->state());
  auto after = DecodePageToken("jobs", filter_text, request->page_token());
  if (!after.ok()) return ToGrpc(after.status());
  auto page = FetchBoundedPage<pb::Job>(
      *size, *after, PageBudget(), kItemChunk,
      [&](int n, const std::string& from) { return store_.ListJobs(request->state(), n, from); },
      [](const pb::Job& j) { return IdOf(j.name()); });
  if (!page.ok()) return ToGrpc(page.status());
  for (auto& j : page->items) *response->add_jobs() = std::move(j);
  response->set_next_page_token(EncodePageToken("jobs", filter_text, page->next_key));
  return grpc::Status::OK;
}

grpc::Status PolicyReuseService::CancelJob(grpc::ServerContext* context,
                                           const pb::CancelJobRequest* request, pb::Job* response) {
  if (auto s = Admit(context); !s.ok()) return s;
  auto id = ParseJobName("name", request->name());
  if (!id.ok()) return ToGrpc(id.status());
  auto job = scheduler_.Cancel(*id);
  if (!job.ok()) return ToGrpc(job.status());
  *response = *std::move(job);
  return grpc::Status::OK;
}

grpc::Status PolicyReuseService::DeleteJob(grpc::ServerContext* context,
                                           const pb::DeleteJobRequest* request,
                                           google::protobuf::Empty*) {
  if (auto s = Admit(context); !s.ok()) return s;
  auto id = ParseJobName("name", request->name());
  if (!id.ok()) return ToGrpc(id.status());
  return ToGrpc(store_.DeleteJob(*id));
}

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
  auto id = ParseJobName("name", request.name());
  if (!id.ok()) return RefuseWatch(ToGrpc(id.status()));
  if (request.after_sequence() < 0) {
    return RefuseWatch(ToGrpc(absl::InvalidArgumentError(absl::StrCat(
        "after_sequence is ", request.after_sequence(), "; it must not be negative"))));
  }
  WatcherLimits::Slot slot;
  if (auto s = watchers_.Acquire(*id, &slot); !s.ok()) return RefuseWatch(ToGrpc(s));
  return StartWatch(watch_context_, *id, request.after_sequence(), form, WatchOptions{},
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
