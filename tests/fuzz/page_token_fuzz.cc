// Page tokens. DecodePageToken on arbitrary text, and the round trip
// key -> EncodePageToken -> DecodePageToken on arbitrary keys.
#include <cstddef>
#include <cstdint>

#include "server/names.h"
#include "tests/fuzz/fuzz_check.h"

using namespace policy_reuse::server;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const absl::string_view input(reinterpret_cast<const char*>(data), size);

  auto key = DecodePageToken(input);
  if (key.ok()) {
    FUZZ_CHECK(input.empty() == key->empty());
    // What a token decodes to, re-encoded, decodes to the same key.
    auto again = DecodePageToken(EncodePageToken(*key));
    FUZZ_CHECK(again.ok() && *again == *key);
  } else {
    FUZZ_CHECK(key.status().code() == absl::StatusCode::kInvalidArgument);
  }

  // Every key a list may hand out (the input itself as a key) comes back.
  const std::string token = EncodePageToken(input);
  FUZZ_CHECK(input.empty() == token.empty());
  auto back = DecodePageToken(token);
  FUZZ_CHECK(back.ok() && *back == input);
  return 0;
}
