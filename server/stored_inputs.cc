#include "server/stored_inputs.h"

#include <utility>

#include "absl/strings/str_cat.h"
#include "common/policy_codec.h"
#include "server/names.h"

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

absl::StatusOr<std::shared_ptr<const QTable>> LoadPolicyTable(Store& store, PolicyTableCache& cache,
                                                              const std::string& name,
                                                              const std::string& what,
                                                              const policyreuse::v1::Policy* meta) {
  auto id = ParsePolicyName(what, name);
  if (!id.ok()) return id.status();
  const auto about = [&](const absl::Status& s) {
    return absl::Status(s.code(), absl::StrCat(what, " ", name, ": ", s.message()));
  };
  policyreuse::v1::Policy read;
  if (meta == nullptr) {
    auto policy = store.GetPolicy(*id);
    if (!policy.ok()) return about(policy.status());
    read = *std::move(policy);
    meta = &read;
  }
  const PolicyVersion version = PolicyVersion::Of(*id, *meta);
  if (auto cached = cache.Find(version)) return cached;
  // The store checks the bytes against the row's checksum.
  auto bytes = store.GetPolicyTable(*id);
  if (!bytes.ok()) return about(bytes.status());
  auto q = DecodeQTableBinary(*bytes);
  if (!q.ok()) {
    return absl::DataLossError(absl::StrCat("the stored Q table of ", what, " ", name,
                                            " is damaged: ", q.status().message()));
  }
  auto table = std::make_shared<const QTable>(*std::move(q));
  // The table read is the version asked about unless the policy was
  // replaced between the two reads; then it serves this job, uncached.
  if (QTableChecksumTrailer(*bytes) == version.checksum) cache.Insert(version, table);
  return table;
}

}  // namespace policy_reuse::server
