#include "server/events.h"

#include <time.h>

#include <string>

#include "absl/strings/match.h"
#include "absl/strings/strip.h"
#include "absl/time/clock.h"
#include "absl/time/time.h"
#include "google/protobuf/unknown_field_set.h"

namespace policy_reuse::server {

google::protobuf::Timestamp Now() {
  const int64_t nanos = absl::ToUnixNanos(absl::Now());
  google::protobuf::Timestamp t;
  t.set_seconds(nanos / 1'000'000'000);
  t.set_nanos(static_cast<int32_t>(nanos % 1'000'000'000));
  return t;
}

absl::Time CoarseNow() {
  timespec now{};
  clock_gettime(CLOCK_REALTIME_COARSE, &now);
  return absl::TimeFromTimespec(now);
}

policyreuse::v1::JobEvent StateEvent(policyreuse::v1::JobState state, absl::string_view reason) {
  policyreuse::v1::JobEvent e;
  e.mutable_state_change()->set_state(state);
  e.mutable_state_change()->set_reason(std::string(reason));
  *e.mutable_time() = Now();
  return e;
}

policyreuse::v1::Status ErrorProto(const absl::Status& status) {
  policyreuse::v1::Status error;
  error.set_code(static_cast<int>(status.code()));
  error.set_message(std::string(status.message()));
  return error;
}

void UpgradeLegacyJobError(policyreuse::v1::Job* job) {
  constexpr int kLegacyErrorField = 6;
  google::protobuf::UnknownFieldSet* unknown = job->GetReflection()->MutableUnknownFields(job);
  if (unknown->empty()) return;
  for (int i = 0; i < unknown->field_count(); ++i) {
    const google::protobuf::UnknownField& field = unknown->field(i);
    if (field.number() != kLegacyErrorField ||
        field.type() != google::protobuf::UnknownField::TYPE_LENGTH_DELIMITED) {
      continue;
    }
    absl::string_view text = field.length_delimited();
    if (!job->has_error() && !text.empty()) {
      const bool data_loss = absl::ConsumePrefix(&text, "DATA_LOSS: ");
      *job->mutable_error() = ErrorProto(
          absl::Status(data_loss ? absl::StatusCode::kDataLoss : absl::StatusCode::kUnknown, text));
    }
  }
  unknown->DeleteByNumber(kLegacyErrorField);
}

}  // namespace policy_reuse::server
