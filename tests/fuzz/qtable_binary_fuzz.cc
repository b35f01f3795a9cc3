// DecodeQTableBinary on arbitrary bytes. The PRQT form is canonical (fixed
// layout, exact size, a CRC), so whatever decodes must re-encode to exactly
// the input bytes, and the JSON form of the table must decode to it too.
#include <cstddef>
#include <cstdint>
#include <cstring>

#include "common/policy_codec.h"
#include "tests/fuzz/fuzz_check.h"

using namespace policy_reuse;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const absl::string_view bytes(reinterpret_cast<const char*>(data), size);
  auto q = DecodeQTableBinary(bytes);
  if (!q.ok()) return 0;
  FUZZ_CHECK(q->num_states() >= 1 && q->num_states() <= kMaxPolicyStates);
  FUZZ_CHECK(q->values().size() == static_cast<size_t>(q->num_states()) * kNumActions);
  FUZZ_CHECK(EncodeQTableBinary(*q) == bytes);

  auto from_json = DecodeQTableJson(EncodeQTableJson(*q));
  FUZZ_CHECK(from_json.ok());
  // Bit for bit, so that -0.0 and 0.0 count as different.
  FUZZ_CHECK(from_json->values().size() == q->values().size());
  FUZZ_CHECK(std::memcmp(from_json->values().data(), q->values().data(),
                         q->values().size() * sizeof(double)) == 0);
  return 0;
}
