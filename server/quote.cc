#include "server/quote.h"

#include "absl/strings/escaping.h"
#include "absl/strings/str_cat.h"

namespace policy_reuse::server {

std::string Quote(absl::string_view value) {
  if (value.size() <= kMaxQuotedBytes) return absl::StrCat("'", absl::CHexEscape(value), "'");
  return absl::StrCat("'", absl::CHexEscape(value.substr(0, kMaxQuotedBytes)), "...' (",
                      value.size(), " bytes)");
}

}  // namespace policy_reuse::server
