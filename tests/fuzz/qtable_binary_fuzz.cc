// DecodeQTableBinary on arbitrary bytes. The PRQT form is canonical (fixed
// layout, exact size, a CRC), so whatever decodes must re-encode to exactly
// the input bytes, and the JSON form of the table must decode to it too.
// Inputs are tried as they are and with their CRC fixed up.
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <string>

#include "common/policy_codec.h"
#include "tests/fuzz/fuzz_check.h"

using namespace policy_reuse;

namespace {

void Check(absl::string_view bytes) {
  auto q = DecodeQTableBinary(bytes);
  if (!q.ok()) return;
  FUZZ_CHECK(q->num_states() >= 1 && q->num_states() <= kMaxPolicyStates);
  FUZZ_CHECK(q->values().size() == static_cast<size_t>(q->num_states()) * kNumActions);
  FUZZ_CHECK(EncodeQTableBinary(*q) == bytes);

  auto from_json = DecodeQTableJson(EncodeQTableJson(*q));
  FUZZ_CHECK(from_json.ok());
  // Bit for bit, so that -0.0 and 0.0 count as different.
  FUZZ_CHECK(from_json->values().size() == q->values().size());
  FUZZ_CHECK(std::memcmp(from_json->values().data(), q->values().data(),
                         q->values().size() * sizeof(double)) == 0);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string bytes(reinterpret_cast<const char*>(data), size);
  Check(bytes);
  // Random bytes almost never carry a valid CRC, which would stop every
  // input at the checksum: also decode the input with its last four bytes
  // replaced by the right CRC, to reach the checks behind it.
  if (bytes.size() >= 4) {
    std::string fixed = bytes.substr(0, bytes.size() - 4);
    const uint32_t crc = Crc32(fixed);
    for (int i = 0; i < 4; ++i) fixed.push_back(static_cast<char>((crc >> (8 * i)) & 0xff));
    Check(fixed);
  }
  return 0;
}
