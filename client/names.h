// Parsing of the short forms people type on the command line into the
// resource names and messages of the public API.
//
// A resource may be given by id or by full name: "office" and
// "domains/office" both mean domains/office. A name of another collection
// ("policies/x" where a domain is wanted) is an error rather than silently
// becoming "domains/policies/x".
#ifndef POLICY_REUSE_CLIENT_NAMES_H_
#define POLICY_REUSE_CLIENT_NAMES_H_

#include <map>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "policyreuse/v1/policy_reuse.pb.h"

namespace prclient {

// Collection ids, as they prefix resource names.
inline constexpr char kDomains[] = "domains";
inline constexpr char kPolicies[] = "policies";
inline constexpr char kJobs[] = "jobs";

// "ID" or "COLLECTION/ID" -> "COLLECTION/ID". The id itself is checked only
// for being non-empty and free of '/': the server owns the naming rules.
absl::StatusOr<std::string> NormalizeName(absl::string_view collection, absl::string_view arg);

// The id part of a name: "policies/p1" -> "p1".
std::string IdOf(absl::string_view name);

// "x,y" (spaces allowed around either number) -> Cell.
absl::StatusOr<policyreuse::v1::Cell> ParseCell(absl::string_view arg);

// Every "x,y" of `args` into the goals of a Task.
absl::StatusOr<policyreuse::v1::Task> ParseTask(const std::vector<std::string>& args);

// Every "key=value" of `args`; a repeated key is an error, an empty value
// is allowed.
absl::StatusOr<std::map<std::string, std::string>> ParseLabels(
    const std::vector<std::string>& args);

// "queued" (any case, with or without the JOB_STATE_ prefix) ->
// JOB_STATE_QUEUED.
absl::StatusOr<policyreuse::v1::JobState> ParseJobState(absl::string_view arg);

// The inverse for display: "x,y" and "x,y;x,y".
std::string FormatCell(const policyreuse::v1::Cell& cell);
std::string FormatTask(const policyreuse::v1::Task& task);

}  // namespace prclient

#endif  // POLICY_REUSE_CLIENT_NAMES_H_
