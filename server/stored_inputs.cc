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

absl::StatusOr<QTable> LoadPolicyTable(Store& store, const std::string& name,
                                       const std::string& what) {
  auto id = ParsePolicyName(what, name);
  if (!id.ok()) return id.status();
  auto bytes = store.GetPolicyTable(*id);
  if (!bytes.ok()) {
    return absl::Status(bytes.status().code(),
                        absl::StrCat(what, " ", name, ": ", bytes.status().message()));
  }
  auto q = DecodeQTableBinary(*bytes);
  if (!q.ok()) {
    return absl::DataLossError(absl::StrCat("the stored Q table of ", what, " ", name,
                                            " is damaged: ", q.status().message()));
  }
  return q;
}

}  // namespace policy_reuse::server
