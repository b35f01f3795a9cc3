#include "server/names.h"

#include "absl/strings/escaping.h"
#include "absl/strings/match.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "server/quote.h"

namespace policy_reuse::server {
namespace {

// Version 2 tokens carry the list and a hash of its filter as well as the
// last key; version 1 tokens (the key only) are no longer accepted.
constexpr absl::string_view kTokenVersion = "v2";

// FNV-1a, 64 bits: stable across processes and releases, unlike std::hash,
// so a token stays valid across a server restart.
uint64_t Fnv1a(absl::string_view text) {
  uint64_t h = 14695981039346656037ULL;
  for (const char c : text) {
    h ^= static_cast<unsigned char>(c);
    h *= 1099511628211ULL;
  }
  return h;
}

absl::StatusOr<std::string> ParseWithPrefix(absl::string_view field, absl::string_view name,
                                            absl::string_view prefix) {
  if (name.empty()) return absl::InvalidArgumentError(absl::StrCat(field, " is required"));
  if (!absl::StartsWith(name, prefix)) {
    return absl::InvalidArgumentError(
        absl::StrCat(field, " is ", Quote(name), "; expected '", prefix, "{id}'"));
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
        absl::StrCat(field, " has id ", Quote(id),
                     "; ids are 1-63 characters of a-z, 0-9 and '-', starting with a letter"));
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
  // Canonical decimal only: "jobs/1", never "jobs/+1", "jobs/ 1" or
  // "jobs/0001", so that one job has exactly one name (clients compare and
  // store names as strings).
  const absl::string_view digits =
      absl::StartsWith(name, "jobs/") ? name.substr(5) : absl::string_view();
  bool ok = !digits.empty() && digits.size() <= 18 && digits[0] != '0';
  for (const char c : digits) ok = ok && c >= '0' && c <= '9';
  int64_t id = 0;
  if (!ok || !absl::SimpleAtoi(digits, &id) || id <= 0) {
    return absl::InvalidArgumentError(absl::StrCat(
        field, " is ", Quote(name), "; expected 'jobs/{number}', the number in plain decimal"));
  }
  return id;
}

std::string DomainName(absl::string_view id) { return absl::StrCat("domains/", id); }
std::string PolicyName(absl::string_view id) { return absl::StrCat("policies/", id); }
std::string JobName(int64_t id) { return absl::StrCat("jobs/", id); }

std::string EncodePageToken(absl::string_view list, absl::string_view filter,
                            absl::string_view key) {
  if (key.empty()) return "";
  return absl::WebSafeBase64Escape(
      absl::StrCat(kTokenVersion, ":", list, ":", absl::Hex(Fnv1a(filter)), ":", key));
}

std::string IdOfName(absl::string_view name) {
  return std::string(name.substr(name.find('/') + 1));
}

absl::StatusOr<std::string> DecodePageToken(absl::string_view list, absl::string_view filter,
                                            absl::string_view token) {
  if (token.empty()) return std::string();
  std::string raw;
  const std::string prefix =
      absl::StrCat(kTokenVersion, ":", list, ":", absl::Hex(Fnv1a(filter)), ":");
  if (!absl::WebSafeBase64Unescape(token, &raw) || !absl::StartsWith(raw, kTokenVersion)) {
    return absl::InvalidArgumentError(
        "page_token is not valid; pass the next_page_token of the previous response");
  }
  if (!absl::StartsWith(raw, prefix) || raw.size() == prefix.size()) {
    return absl::InvalidArgumentError(absl::StrCat(
        "page_token belongs to another list or another filter; a token is only valid for the ",
        list, " list it came from, with the same filter"));
  }
  return raw.substr(prefix.size());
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
