#include "server/stored_inputs.h"

#include <utility>

#include "absl/strings/str_cat.h"
#include "common/policy_codec.h"
#include "server/names.h"
#include "server/validation.h"

namespace policy_reuse::server {

absl::StatusOr<GridMap> LoadDomainMap(Store& store, const policyreuse::v1::JobSpec& spec) {
  auto domain_id = ParseDomainName("spec.domain", spec.domain());
  if (!domain_id.ok()) return domain_id.status();
  auto domain = store.GetDomain(*domain_id);
  if (!domain.ok()) return domain.status();
  auto map = GridMap::Parse(domain->map_text());
  if (!map.ok()) {
    return absl::DataLossError(
        absl::StrCat("the stored map of ", spec.domain(), " is damaged: ", map.status().message()));
  }
  return map;
}

namespace {

// The Q table of policy `id` (its metadata `meta` says which version) from
// `cache`, or else read from the store, checked, decoded and cached.
absl::StatusOr<std::shared_ptr<const QTable>> TableOf(Store& store, PolicyTableCache& cache,
                                                      const std::string& id,
                                                      const policyreuse::v1::Policy& meta) {
  const PolicyVersion version = PolicyVersion::Of(id, meta);
  if (auto cached = cache.Find(version)) return cached;
  // The store checks the bytes against the row's checksum.
  auto bytes = store.GetPolicyTable(id);
  if (!bytes.ok()) return bytes.status();
  auto q = DecodeQTableBinary(*bytes);
  if (!q.ok()) {
    return absl::DataLossError(
        absl::StrCat("the stored Q table is damaged: ", q.status().message()));
  }
  auto table = std::make_shared<const QTable>(*std::move(q));
  // The table read is the version asked about unless the policy was
  // replaced between the two reads; then it serves this job, uncached.
  if (QTableChecksumTrailer(*bytes) == version.checksum) cache.Insert(version, table);
  return table;
}

}  // namespace

absl::StatusOr<std::vector<StoredPolicy>> LoadPolicies(
    Store& store, PolicyTableCache& cache,
    const google::protobuf::RepeatedPtrField<std::string>& names, const std::string& what) {
  auto named = FindNamedPolicies(store, names, absl::StrCat(what, " policies"));
  if (!named.ok()) return named.status();
  std::vector<StoredPolicy> policies;
  policies.reserve(named->size());
  for (size_t i = 0; i < named->size(); ++i) {
    NamedPolicy& p = (*named)[i];
    const auto about = [&](const absl::Status& s) {
      return absl::Status(s.code(), absl::StrCat(what, " ", names[i], ": ", s.message()));
    };
    if (!p.policy.has_value()) {
      return about(absl::NotFoundError(absl::StrCat(names[i], " does not exist")));
    }
    auto table = TableOf(store, cache, p.id, *p.policy);
    if (!table.ok()) return about(table.status());
    policies.push_back({*std::move(p.policy), *std::move(table)});
  }
  return policies;
}

absl::StatusOr<std::shared_ptr<const QTable>> LoadPolicyTable(Store& store, PolicyTableCache& cache,
                                                              const std::string& name,
                                                              const std::string& what) {
  google::protobuf::RepeatedPtrField<std::string> names;
  names.Add()->assign(name);
  auto policies = LoadPolicies(store, cache, names, what);
  if (!policies.ok()) return policies.status();
  return std::move(policies->front().table);
}

}  // namespace policy_reuse::server
