// DecodeQTableJson on arbitrary text. A table that decodes round-trips:
// decode -> encode -> decode gives the same table (bit for bit), through
// the JSON form and through the binary one.
#include <cstddef>
#include <cstdint>
#include <cstring>

#include "common/policy_codec.h"
#include "tests/fuzz/fuzz_check.h"

using namespace policy_reuse;

namespace {

bool SameBits(const QTable& a, const QTable& b) {
  return a.num_states() == b.num_states() && a.values().size() == b.values().size() &&
         std::memcmp(a.values().data(), b.values().data(), a.values().size() * sizeof(double)) == 0;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const absl::string_view json(reinterpret_cast<const char*>(data), size);
  auto q = DecodeQTableJson(json);
  if (!q.ok()) return 0;
  FUZZ_CHECK(q->num_states() >= 1 && q->num_states() <= kMaxPolicyStates);
  for (const double v : q->values()) FUZZ_CHECK(std::isfinite(v));

  const std::string encoded = EncodeQTableJson(*q);
  auto again = DecodeQTableJson(encoded);
  FUZZ_CHECK(again.ok());
  FUZZ_CHECK(SameBits(*q, *again));
  FUZZ_CHECK(EncodeQTableJson(*again) == encoded);

  auto binary = DecodeQTableBinary(EncodeQTableBinary(*q));
  FUZZ_CHECK(binary.ok());
  FUZZ_CHECK(SameBits(*q, *binary));
  return 0;
}
