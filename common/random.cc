#include "common/random.h"

#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "absl/strings/string_view.h"

namespace policy_reuse {
namespace {

using Uint128 = pcg_extras::pcg128_t;

// Decimal digits by hand rather than through a stream: no locale, no
// stream flags, and Debian's pcg-cpp has no working operator<< for 128 bits.
std::string Decimal(Uint128 v) {
  char buffer[40];  // 2^128 has 39 digits.
  char* end = buffer + sizeof(buffer);
  char* p = end;
  do {
    *--p = static_cast<char>('0' + static_cast<int>(v % 10));
    v /= 10;
  } while (v != 0);
  return std::string(p, end);
}

// Canonical decimal only (no sign, no leading zero, no space), below 2^128.
bool ParseDecimal(absl::string_view text, Uint128& out) {
  if (text.empty() || text.size() > 39 || (text.size() > 1 && text[0] == '0')) return false;
  constexpr Uint128 kMax = ~Uint128(0);
  Uint128 v = 0;
  for (const char c : text) {
    if (c < '0' || c > '9') return false;
    const auto digit = static_cast<unsigned>(c - '0');
    if (v > (kMax - digit) / 10) return false;  // v * 10 + digit would wrap.
    v = v * 10 + digit;
  }
  out = v;
  return true;
}

}  // namespace

std::string SaveRngState(const Rng& rng) {
  return absl::StrCat(Decimal(Rng::multiplier()), " ", Decimal(rng.increment()), " ",
                      Decimal(rng.state_));
}

absl::Status LoadRngState(const std::string& state, Rng& rng) {
  const std::vector<absl::string_view> fields = absl::StrSplit(state, ' ');
  Uint128 multiplier = 0;
  Uint128 increment = 0;
  Uint128 value = 0;
  if (fields.size() != 3 || !ParseDecimal(fields[0], multiplier) ||
      !ParseDecimal(fields[1], increment) || !ParseDecimal(fields[2], value)) {
    return absl::InvalidArgumentError(
        "random generator state is not a pcg64 state (three decimal numbers)");
  }
  if (multiplier != Rng::multiplier()) {
    return absl::InvalidArgumentError(absl::StrCat("random generator state has multiplier ",
                                                   fields[0], ", not pcg64's; another engine's?"));
  }
  if ((increment & 1) == 0) {
    return absl::InvalidArgumentError("random generator state has an even increment");
  }
  rng.set_stream(increment >> 1);  // Sets the increment back to (that << 1) | 1.
  rng.state_ = value;
  return absl::OkStatus();
}

}  // namespace policy_reuse
