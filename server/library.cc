#include "server/library.h"

#include <algorithm>
#include <string>

#include "absl/random/random.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "common/environment.h"
#include "common/evaluation.h"
#include "common/grid_map.h"
#include "common/policy_codec.h"
#include "server/events.h"
#include "server/job_runner.h"
#include "server/names.h"
#include "server/paging.h"
#include "server/policy_message.h"

namespace policy_reuse::server {
namespace {

// Largest accepted map text: a 1024x1024 map with line breaks.
constexpr size_t kMaxMapBytes = 1025 * 1024 + 16;
// Store rows read per query when filling a list page: a few maximal
// domains, or many small policies.
constexpr int kDomainChunk = 4;
constexpr int kPolicyChunk = 50;

absl::Status WithField(absl::string_view field, const absl::Status& s) {
  if (s.ok()) return s;
  return absl::Status(s.code(), absl::StrCat(field, ": ", s.message()));
}

// The filter's canonical text, to which a page token is bound: domain, goal
// set and labels (sorted, by the map), each length-prefixed so that no two
// filters share a text.
std::string FilterText(const PolicyFilter& filter) {
  std::string text;
  for (const std::string* part : {&filter.domain_id, &filter.goals_key})
    absl::StrAppend(&text, part->size(), ":", *part);
  for (const auto& [k, v] : filter.labels)
    absl::StrAppend(&text, k.size(), ":", k, v.size(), ":", v);
  return text;
}

}  // namespace

// --- Domains ---

absl::StatusOr<pb::Domain> Library::CreateDomain(const pb::CreateDomainRequest& request) {
  if (auto s = ValidateId("domain_id", request.domain_id()); !s.ok()) return s;
  const std::string& text = request.domain().map_text();
  if (text.size() > kMaxMapBytes) {
    return absl::InvalidArgumentError(
        absl::StrCat("domain.map_text is ", text.size(), " bytes; at most ", kMaxMapBytes));
  }
  auto map = GridMap::Parse(text);
  if (!map.ok()) return WithField("domain.map_text", map.status());
  if (map->free_cells().size() < 2) {
    return absl::InvalidArgumentError(
        absl::StrCat("domain.map_text has ", map->free_cells().size(),
                     " free cell(s); a task needs a goal and a start cell, so at least 2"));
  }
  pb::Domain domain;
  domain.set_name(DomainName(request.domain_id()));
  domain.set_map_text(map->ToText());
  domain.set_width(map->width());
  domain.set_height(map->height());
  domain.set_num_states(map->num_cells());
  *domain.mutable_create_time() = Now();
  if (auto s = store_.CreateDomain(domain); !s.ok()) return s;
  return domain;
}

absl::StatusOr<pb::Domain> Library::GetDomain(const pb::GetDomainRequest& request) {
  auto id = ParseDomainName("name", request.name());
  if (!id.ok()) return id.status();
  return store_.GetDomain(*id);
}

absl::StatusOr<pb::ListDomainsResponse> Library::ListDomains(
    const pb::ListDomainsRequest& request) {
  auto page = ReadListPage<pb::Domain>(
      "domains", "", request.page_size(), request.page_token(),
      PageBudgetBytes(options_.max_message_bytes), kDomainChunk,
      [&](int n, const std::string& after) { return store_.ListDomains(n, after); },
      [](const pb::Domain& d) { return IdOfName(d.name()); });
  if (!page.ok()) return page.status();
  pb::ListDomainsResponse response;
  for (pb::Domain& d : page->items) *response.add_domains() = std::move(d);
  response.set_next_page_token(std::move(page->next_page_token));
  return response;
}

absl::Status Library::DeleteDomain(const pb::DeleteDomainRequest& request) {
  auto id = ParseDomainName("name", request.name());
  if (!id.ok()) return id.status();
  return store_.DeleteDomain(*id);
}

// --- Policies ---

absl::StatusOr<std::unique_ptr<Library::Import>> Library::BeginImport() {
  std::unique_ptr<Import> import(new Import(open_imports_, options_));
  if (!import->slot_.ok()) {
    return absl::ResourceExhaustedError(
        absl::StrCat("more than ", options_.max_concurrent_imports,
                     " ImportPolicy streams at once (the server's --max_concurrent_imports); "
                     "retry when one has ended"));
  }
  return import;
}

absl::StatusOr<pb::Policy> Library::FinishImport(Import& import) {
  PolicyUpload& upload = import.upload_;
  if (auto s = upload.Finish(); !s.ok()) return s;
  const pb::Policy& in = upload.policy();
  std::string policy_id = upload.policy_id();
  if (policy_id.empty()) {
    absl::BitGen gen;
    policy_id = absl::StrFormat("p-%012x", absl::Uniform<uint64_t>(gen) & 0xffffffffffffULL);
  } else if (auto s = ValidateId("policy_id", policy_id); !s.ok()) {
    return s;
  }
  auto domain_id = ParseDomainName("policy.domain", in.domain());
  if (!domain_id.ok()) return domain_id.status();
  auto domain = store_.GetDomain(*domain_id);
  if (!domain.ok()) return WithField("policy.domain", domain.status());
  auto map = GridMap::Parse(domain->map_text());
  if (!map.ok()) return absl::DataLossError("stored map is invalid");
  auto task = TaskFromProto("policy.task", in.task(), *map, options_.max_goals);
  if (!task.ok()) return task.status();
  if (in.display_name().size() > 256) {
    return absl::InvalidArgumentError("policy.display_name is longer than 256 bytes");
  }
  if (auto s = ValidateLabels("policy.labels", in.labels()); !s.ok()) return s;
  auto q = upload.TakeTable(map->num_cells());
  if (!q.ok()) return q.status();

  auto env = Environment::Create(*map, *task);
  if (!env.ok()) return env.status();
  Rng rng = MakeRng(0, 0);
  const GreedyTest test = TestGreedy(*env, *q, LearningParams{}, kPolicyTestTrials, rng);
  const std::string bytes = EncodeQTableBinary(*q);
  pb::Policy policy = NewPolicyMessage(DescribeImport(policy_id, in), *q, bytes, test.mean_gain);
  if (auto s = store_.InsertPolicy(policy, bytes); !s.ok()) return s;
  return policy;
}

absl::StatusOr<pb::Policy> Library::GetPolicy(const pb::GetPolicyRequest& request) {
  auto id = ParsePolicyName("name", request.name());
  if (!id.ok()) return id.status();
  if (!pb::PolicyView_IsValid(request.view())) {
    return absl::InvalidArgumentError(
        absl::StrCat("view is ", request.view(),
                     "; expected POLICY_VIEW_UNSPECIFIED, POLICY_VIEW_BASIC or POLICY_VIEW_FULL"));
  }
  auto policy = store_.GetPolicy(*id);
  if (!policy.ok() || request.view() != pb::POLICY_VIEW_FULL) return policy;
  if (static_cast<int64_t>(policy->num_states()) * kNumActions > options_.max_inline_values) {
    return absl::FailedPreconditionError(absl::StrCat(
        policy->name(), " has ", policy->num_states(),
        " states, too many for the POLICY_VIEW_FULL view; use ExportPolicy, which streams"));
  }
  auto bytes = store_.GetPolicyTable(*id);
  if (!bytes.ok()) return bytes.status();
  auto q = DecodeQTableBinary(*bytes);
  if (!q.ok()) return absl::DataLossError(q.status().message());
  FillFullView(*q, &*policy);
  // Also below a smaller --max_message_bytes: a clear error instead of
  // gRPC's "Sent message larger than max".
  if (policy->ByteSizeLong() > static_cast<size_t>(options_.max_message_bytes)) {
    return absl::FailedPreconditionError(
        absl::StrCat(policy->name(), " in the POLICY_VIEW_FULL view is ", policy->ByteSizeLong(),
                     " bytes, more than the server's --max_message_bytes (",
                     options_.max_message_bytes, "); use ExportPolicy, which streams"));
  }
  return policy;
}

absl::StatusOr<pb::ListPoliciesResponse> Library::ListPolicies(
    const pb::ListPoliciesRequest& request) {
  PolicyFilter filter;
  if (!request.domain().empty()) {
    auto id = ParseDomainName("domain", request.domain());
    if (!id.ok()) return id.status();
    filter.domain_id = *id;
  }
  if (request.has_task() && request.task().goals_size() > 0) {
    if (auto s = CheckGoalCount("task", request.task(), options_.max_goals); !s.ok()) return s;
    filter.goals_key = GoalsKey(request.task());
  }
  if (auto s = ValidateLabels("labels", request.labels()); !s.ok()) return s;
  filter.labels.insert(request.labels().begin(), request.labels().end());
  auto page = ReadListPage<pb::Policy>(
      "policies", FilterText(filter), request.page_size(), request.page_token(),
      PageBudgetBytes(options_.max_message_bytes), kPolicyChunk,
      [&](int n, const std::string& after) { return store_.ListPolicies(filter, n, after); },
      [](const pb::Policy& p) { return IdOfName(p.name()); });
  if (!page.ok()) return page.status();
  pb::ListPoliciesResponse response;
  for (pb::Policy& p : page->items) *response.add_policies() = std::move(p);
  response.set_next_page_token(std::move(page->next_page_token));
  return response;
}

absl::Status Library::DeletePolicy(const pb::DeletePolicyRequest& request) {
  auto id = ParsePolicyName("name", request.name());
  if (!id.ok()) return id.status();
  return store_.DeletePolicy(*id);
}

absl::Status Library::ExportPolicy(const pb::ExportPolicyRequest& request,
                                   absl::FunctionRef<bool(const pb::ExportPolicyResponse&)> write) {
  auto id = ParsePolicyName("name", request.name());
  if (!id.ok()) return id.status();
  if (request.format() != pb::EXPORT_FORMAT_UNSPECIFIED &&
      request.format() != pb::EXPORT_FORMAT_BINARY && request.format() != pb::EXPORT_FORMAT_JSON) {
    return absl::InvalidArgumentError("format is not a known ExportFormat");
  }
  auto policy = store_.GetPolicy(*id);
  if (!policy.ok()) return policy.status();
  auto bytes = store_.GetPolicyTable(*id);
  if (!bytes.ok()) return bytes.status();
  std::string data = *std::move(bytes);
  if (request.format() == pb::EXPORT_FORMAT_JSON) {
    auto q = DecodeQTableBinary(data);
    if (!q.ok()) return absl::DataLossError(q.status().message());
    data = EncodeQTableJson(*q);
  }
  // Chunks of 64 KiB, or less when --max_message_bytes is smaller: the
  // first message also carries the metadata, and every message some framing.
  const size_t limit = static_cast<size_t>(std::max(options_.max_message_bytes, 1));
  const size_t overhead = policy->ByteSizeLong() + 64;
  const size_t chunk = std::max<size_t>(
      std::min<size_t>(size_t{64} << 10, limit > overhead ? limit - overhead : 0), 256);
  size_t offset = 0;
  do {
    pb::ExportPolicyResponse message;
    if (offset == 0) *message.mutable_policy() = *policy;
    const size_t n = std::min(chunk, data.size() - offset);
    message.set_data(data.substr(offset, n));
    offset += n;
    if (!write(message)) return absl::CancelledError("client went away");
  } while (offset < data.size());
  return absl::OkStatus();
}

}  // namespace policy_reuse::server
