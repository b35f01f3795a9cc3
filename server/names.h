// Resource names of the API ("domains/{id}", "policies/{id}", "jobs/{n}")
// and the checks that turn a bad one into INVALID_ARGUMENT naming the field.
#ifndef POLICY_REUSE_SERVER_NAMES_H_
#define POLICY_REUSE_SERVER_NAMES_H_

#include <cstdint>
#include <string>

#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"

namespace policy_reuse::server {

// 1-63 characters of [a-z0-9-], starting with a letter.
absl::Status ValidateId(absl::string_view field, absl::string_view id);

// The {id} of "domains/{id}" in `field`.
absl::StatusOr<std::string> ParseDomainName(absl::string_view field, absl::string_view name);
absl::StatusOr<std::string> ParsePolicyName(absl::string_view field, absl::string_view name);
// "jobs/{n}" with n in canonical decimal: no sign, space or leading zero.
absl::StatusOr<int64_t> ParseJobName(absl::string_view field, absl::string_view name);

std::string DomainName(absl::string_view id);
std::string PolicyName(absl::string_view id);
std::string JobName(int64_t id);
// The {id} of a well-formed name of any collection ("jobs/7" -> "7"): the
// key the store orders a list by.
std::string IdOfName(absl::string_view name);

// Opaque page tokens wrapping the last key of the previous page, bound to
// the list ("domains", "policies", "jobs") and to a canonical text of its
// filter: a token from another list, or from the same list with another
// filter, is INVALID_ARGUMENT rather than a silently wrong page.
std::string EncodePageToken(absl::string_view list, absl::string_view filter,
                            absl::string_view key);
absl::StatusOr<std::string> DecodePageToken(absl::string_view list, absl::string_view filter,
                                            absl::string_view token);

// page_size 0 means the default (50); negative is an error; above 1000 is
// clamped to 1000.
absl::StatusOr<int> PageSize(int requested);

}  // namespace policy_reuse::server

#endif  // POLICY_REUSE_SERVER_NAMES_H_
