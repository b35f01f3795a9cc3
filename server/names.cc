#include "server/names.h"

#include "absl/strings/escaping.h"
#include "absl/strings/match.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"

namespace policy_reuse::server {
namespace {

constexpr absl::string_view kTokenPrefix = "v1:";

absl::StatusOr<std::string> ParseWithPrefix(absl::string_view field, absl::string_view name,
                                            absl::string_view prefix) {
  if (name.empty()) return absl::InvalidArgumentError(absl::StrCat(field, " is required"));
  if (!absl::StartsWith(name, prefix)) {
    return absl::InvalidArgumentError(
        absl::StrCat(field, " is '", name, "'; expected '", prefix, "{id}'"));
  }
  const absl::string_view id = name.substr(prefix.size());
  if (auto s = ValidateId(field, id); !s.ok()) return s;
  return std::string(id);
}

}  // namespace

absl::Status ValidateId(absl::string_view field, absl::string_view id) {
  bool ok = !id.empty() && id.size() <= 63 && id[0] >= 'a' && id[0] <= 'z';
  for (const char c : id) ok = ok && ((c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '-');
  if (!ok) {
    return absl::InvalidArgumentError(
        absl::StrCat(field, " has id '", id,
                     "'; ids are 1-63 characters of a-z, 0-9 and '-', starting with a letter"));
  }
  return absl::OkStatus();
}

absl::StatusOr<std::string> ParseDomainName(absl::string_view field, absl::string_view name) {
  return ParseWithPrefix(field, name, "domains/");
}

absl::StatusOr<std::string> ParsePolicyName(absl::string_view field, absl::string_view name) {
  return ParseWithPrefix(field, name, "policies/");
}

absl::StatusOr<int64_t> ParseJobName(absl::string_view field, absl::string_view name) {
  if (name.empty()) return absl::InvalidArgumentError(absl::StrCat(field, " is required"));
  // Only the canonical decimal form, as JobName writes it: SimpleAtoi alone
  // also takes "+1", " 1" and "0001", which would give one job many names.
  const absl::string_view digits = absl::StartsWith(name, "jobs/") ? name.substr(5) : "";
  bool canonical = !digits.empty() && digits.size() <= 18 && digits[0] != '0';
  for (const char c : digits) canonical = canonical && c >= '0' && c <= '9';
  int64_t id = 0;
  if (!canonical || !absl::SimpleAtoi(digits, &id) || id <= 0) {
    return absl::InvalidArgumentError(
        absl::StrCat(field, " is '", name, "'; expected 'jobs/{number}'"));
  }
  return id;
}

std::string DomainName(absl::string_view id) { return absl::StrCat("domains/", id); }
std::string PolicyName(absl::string_view id) { return absl::StrCat("policies/", id); }
std::string JobName(int64_t id) { return absl::StrCat("jobs/", id); }

std::string EncodePageToken(absl::string_view key) {
  if (key.empty()) return "";
  return absl::WebSafeBase64Escape(absl::StrCat(kTokenPrefix, key));
}

absl::StatusOr<std::string> DecodePageToken(absl::string_view token) {
  if (token.empty()) return std::string();
  std::string raw;
  if (!absl::WebSafeBase64Unescape(token, &raw) || !absl::StartsWith(raw, kTokenPrefix) ||
      raw.size() == kTokenPrefix.size()) {
    return absl::InvalidArgumentError(
        "page_token is not valid; pass the next_page_token of the previous response");
  }
  return raw.substr(kTokenPrefix.size());
}

absl::StatusOr<int> PageSize(int requested) {
  if (requested < 0) {
    return absl::InvalidArgumentError(
        absl::StrCat("page_size is ", requested, "; it must not be negative"));
  }
  if (requested == 0) return 50;
  return std::min(requested, 1000);
}

}  // namespace policy_reuse::server
