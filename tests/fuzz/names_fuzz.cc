// The resource-name parsers on arbitrary text. A name that parses is in
// canonical form: formatting what was parsed gives back the very same name
// (so one resource never has two accepted names), and every error is
// INVALID_ARGUMENT.
#include <cstddef>
#include <cstdint>

#include "server/names.h"
#include "tests/fuzz/fuzz_check.h"

using namespace policy_reuse::server;

namespace {

void CheckError(const absl::Status& s) {
  FUZZ_CHECK(s.code() == absl::StatusCode::kInvalidArgument);
  FUZZ_CHECK(!s.message().empty());
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const absl::string_view name(reinterpret_cast<const char*>(data), size);

  if (auto id = ParseDomainName("name", name); id.ok()) {
    FUZZ_CHECK(ValidateId("id", *id).ok());
    FUZZ_CHECK(DomainName(*id) == name);
  } else {
    CheckError(id.status());
  }
  if (auto id = ParsePolicyName("name", name); id.ok()) {
    FUZZ_CHECK(ValidateId("id", *id).ok());
    FUZZ_CHECK(PolicyName(*id) == name);
  } else {
    CheckError(id.status());
  }
  if (auto id = ParseJobName("name", name); id.ok()) {
    FUZZ_CHECK(*id > 0);
    FUZZ_CHECK(JobName(*id) == name);
  } else {
    CheckError(id.status());
  }
  if (auto s = ValidateId("id", name); s.ok()) {
    FUZZ_CHECK(!name.empty() && name.size() <= 63);
    auto parsed = ParsePolicyName("name", PolicyName(name));
    FUZZ_CHECK(parsed.ok() && *parsed == name);
  } else {
    CheckError(s);
  }
  return 0;
}
