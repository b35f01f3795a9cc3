#include "server/events.h"

#include <string>

#include "absl/time/clock.h"
#include "absl/time/time.h"

namespace policy_reuse::server {

google::protobuf::Timestamp Now() {
  const int64_t nanos = absl::ToUnixNanos(absl::Now());
  google::protobuf::Timestamp t;
  t.set_seconds(nanos / 1'000'000'000);
  t.set_nanos(static_cast<int32_t>(nanos % 1'000'000'000));
  return t;
}

policyreuse::v1::JobEvent StateEvent(policyreuse::v1::JobState state, absl::string_view reason) {
  policyreuse::v1::JobEvent e;
  e.mutable_state_change()->set_state(state);
  e.mutable_state_change()->set_reason(std::string(reason));
  *e.mutable_time() = Now();
  return e;
}

}  // namespace policy_reuse::server
