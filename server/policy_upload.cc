#include "server/policy_upload.h"

#include <utility>

#include "absl/strings/str_cat.h"
#include "common/policy_codec.h"
#include "server/validation.h"

namespace policy_reuse::server {

absl::Status PolicyUpload::Add(pb::ImportPolicyRequest& message) {
  const int64_t index = messages_++;
  if (index == 0) {
    if (!message.has_policy()) {
      return absl::InvalidArgumentError(
          "policy is unset in the first message; it carries the policy's domain and task");
    }
    if (!pb::ExportFormat_IsValid(message.format())) {
      return absl::InvalidArgumentError(
          absl::StrCat("format is ", message.format(),
                       "; expected EXPORT_FORMAT_UNSPECIFIED, EXPORT_FORMAT_BINARY or "
                       "EXPORT_FORMAT_JSON"));
    }
  } else if (!message.policy_id().empty() || message.has_policy() || message.format() != 0) {
    return absl::InvalidArgumentError(absl::StrCat(
        "message ", index + 1,
        " of the stream sets policy_id, policy or format; only the first message may, later "
        "ones carry data only"));
  } else if (message.data().empty()) {
    // So that the stream's length is bounded by --max_import_bytes too.
    return absl::InvalidArgumentError(
        absl::StrCat("message ", index + 1,
                     " of the stream has no data; after the first, every "
                     "message carries a chunk of the table"));
  }
  const int64_t total = static_cast<int64_t>(data_.size() + message.data().size());
  if (total > max_data_bytes_) {
    return absl::ResourceExhaustedError(
        absl::StrCat("data adds up to more than ", max_data_bytes_, " bytes at message ", index + 1,
                     ", the server's --max_import_bytes; send the table in EXPORT_FORMAT_BINARY, "
                     "its smallest form"));
  }
  if (index == 0) {
    data_ = std::move(*message.mutable_data());
    message.clear_data();
    first_ = std::move(message);
  } else {
    data_.append(message.data());
  }
  return absl::OkStatus();
}

absl::Status PolicyUpload::Finish() const {
  if (messages_ == 0) {
    return absl::InvalidArgumentError("the stream is empty; the first message must set policy");
  }
  if (!data_.empty() && first_.policy().has_q_table()) {
    return absl::InvalidArgumentError(
        "policy.q_table and data are both set; send the table one way, not both");
  }
  return absl::OkStatus();
}

absl::StatusOr<QTable> PolicyUpload::TakeTable(int expected_states) {
  if (data_.empty()) {
    return QTableFromProto("policy.q_table", first_.policy().q_table(), expected_states);
  }
  const std::string data = std::move(data_);
  data_.clear();
  const bool json = first_.format() == pb::EXPORT_FORMAT_JSON;
  absl::StatusOr<QTable> q = json ? DecodeQTableJson(data) : DecodeQTableBinary(data);
  if (!q.ok()) {
    return absl::InvalidArgumentError(
        absl::StrCat("data (", json ? "EXPORT_FORMAT_JSON" : "EXPORT_FORMAT_BINARY", ", ",
                     data.size(), " bytes) does not decode: ", q.status().message()));
  }
  if (q->num_states() != expected_states) {
    return absl::InvalidArgumentError(absl::StrCat("data holds a table of ", q->num_states(),
                                                   " states but the domain has ", expected_states));
  }
  return q;
}

}  // namespace policy_reuse::server
