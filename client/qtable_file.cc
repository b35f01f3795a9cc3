#include "client/qtable_file.h"

#include "absl/strings/ascii.h"

namespace prclient {

namespace {

absl::StatusOr<policy_reuse::QTable> DecodeEither(absl::string_view bytes) {
  const absl::string_view trimmed = absl::StripLeadingAsciiWhitespace(bytes);
  return !trimmed.empty() && trimmed.front() == '{' ? policy_reuse::DecodeQTableJson(trimmed)
                                                    : policy_reuse::DecodeQTableBinary(bytes);
}

}  // namespace

absl::StatusOr<std::string> QTableFileToBinary(absl::string_view bytes) {
  absl::StatusOr<policy_reuse::QTable> q = DecodeEither(bytes);
  if (!q.ok()) return q.status();
  return policy_reuse::EncodeQTableBinary(*q);
}

absl::StatusOr<policyreuse::v1::QTable> DecodeQTableFile(absl::string_view bytes) {
  absl::StatusOr<policy_reuse::QTable> q = DecodeEither(bytes);
  if (!q.ok()) return q.status();
  policyreuse::v1::QTable table;
  table.set_num_states(q->num_states());
  table.mutable_values()->Assign(q->values().begin(), q->values().end());
  return table;
}

}  // namespace prclient
