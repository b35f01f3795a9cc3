#include "common/random.h"

#include <locale>
#include <sstream>

namespace policy_reuse {

std::string SaveRngState(const Rng& rng) {
  std::ostringstream out;
  out.imbue(std::locale::classic());  // Digits only, whatever the global locale.
  out << rng;
  return out.str();
}

absl::Status LoadRngState(const std::string& state, Rng& rng) {
  std::istringstream in(state);
  in.imbue(std::locale::classic());
  Rng loaded;
  in >> loaded;
  // The text must be exactly one state: a short or garbled one fails the
  // read, and trailing text means it was something else.
  if (in.fail() || !(in >> std::ws).eof()) {
    return absl::InvalidArgumentError("random generator state does not parse");
  }
  rng = loaded;
  return absl::OkStatus();
}

}  // namespace policy_reuse
