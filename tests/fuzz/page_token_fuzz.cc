// Page tokens. DecodePageToken on arbitrary text, the round trip
// key -> EncodePageToken -> DecodePageToken on arbitrary keys, and that a
// token never decodes for another list or filter.
#include <cstddef>
#include <cstdint>

#include "server/names.h"
#include "tests/fuzz/fuzz_check.h"

using namespace policy_reuse::server;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const absl::string_view input(reinterpret_cast<const char*>(data), size);

  auto key = DecodePageToken("jobs", "state=1", input);
  if (key.ok()) {
    FUZZ_CHECK(input.empty() == key->empty());
    // What a token decodes to, re-encoded, decodes to the same key.
    auto again = DecodePageToken("jobs", "state=1", EncodePageToken("jobs", "state=1", *key));
    FUZZ_CHECK(again.ok() && *again == *key);
  } else {
    FUZZ_CHECK(key.status().code() == absl::StatusCode::kInvalidArgument);
  }

  // Every key a list may hand out (the input itself as a key) comes back.
  const std::string token = EncodePageToken("jobs", "state=1", input);
  FUZZ_CHECK(input.empty() == token.empty());
  auto back = DecodePageToken("jobs", "state=1", token);
  FUZZ_CHECK(back.ok() && *back == input);
  if (!input.empty()) {
    FUZZ_CHECK(!DecodePageToken("policies", "state=1", token).ok());
    FUZZ_CHECK(!DecodePageToken("jobs", "state=2", token).ok());
  }
  return 0;
}
