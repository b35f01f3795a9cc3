#include "client/names.h"

#include "absl/strings/ascii.h"
#include "absl/strings/match.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "absl/strings/str_split.h"

namespace prclient {

namespace pb = ::policyreuse::v1;

namespace {

// "policies" -> "policy", for messages.
absl::string_view Singular(absl::string_view collection) {
  if (collection == kPolicies) return "policy";
  if (collection == kDomains) return "domain";
  if (collection == kJobs) return "job";
  return collection;
}

}  // namespace

absl::StatusOr<std::string> NormalizeName(absl::string_view collection, absl::string_view arg) {
  const std::string prefix = absl::StrCat(collection, "/");
  absl::string_view id = absl::StripAsciiWhitespace(arg);
  if (absl::StartsWith(id, prefix)) id.remove_prefix(prefix.size());
  if (id.empty() || absl::StrContains(id, '/')) {
    return absl::InvalidArgumentError(absl::StrCat("expected a ", Singular(collection),
                                                   " id or name (ID or ", prefix, "ID), got '", arg,
                                                   "'"));
  }
  return absl::StrCat(prefix, id);
}

std::string IdOf(absl::string_view name) {
  const size_t slash = name.rfind('/');
  return std::string(slash == absl::string_view::npos ? name : name.substr(slash + 1));
}

absl::StatusOr<pb::Cell> ParseCell(absl::string_view arg) {
  const std::vector<absl::string_view> parts = absl::StrSplit(arg, ',');
  int x = 0;
  int y = 0;
  if (parts.size() != 2 || !absl::SimpleAtoi(parts[0], &x) || !absl::SimpleAtoi(parts[1], &y)) {
    return absl::InvalidArgumentError(
        absl::StrCat("expected a cell as x,y (column,row), got '", arg, "'"));
  }
  pb::Cell cell;
  cell.set_x(x);
  cell.set_y(y);
  return cell;
}

absl::StatusOr<pb::Task> ParseTask(const std::vector<std::string>& args) {
  pb::Task task;
  for (const std::string& arg : args) {
    absl::StatusOr<pb::Cell> cell = ParseCell(arg);
    if (!cell.ok()) return cell.status();
    *task.add_goals() = *cell;
  }
  return task;
}

absl::StatusOr<std::map<std::string, std::string>> ParseLabels(
    const std::vector<std::string>& args) {
  std::map<std::string, std::string> labels;
  for (const std::string& arg : args) {
    const size_t eq = arg.find('=');
    if (eq == std::string::npos || eq == 0) {
      return absl::InvalidArgumentError(
          absl::StrCat("expected a label as key=value, got '", arg, "'"));
    }
    std::string key = arg.substr(0, eq);
    if (!labels.emplace(key, arg.substr(eq + 1)).second) {
      return absl::InvalidArgumentError(absl::StrCat("label '", key, "' given twice"));
    }
  }
  return labels;
}

absl::StatusOr<pb::JobState> ParseJobState(absl::string_view arg) {
  std::string upper = absl::AsciiStrToUpper(absl::StripAsciiWhitespace(arg));
  if (!absl::StartsWith(upper, "JOB_STATE_")) upper.insert(0, "JOB_STATE_");
  pb::JobState state;
  if (upper != "JOB_STATE_UNSPECIFIED" && pb::JobState_Parse(upper, &state)) return state;
  return absl::InvalidArgumentError(absl::StrCat(
      "unknown job state '", arg, "'; expected queued, running, succeeded, failed or cancelled"));
}

std::string FormatCell(const pb::Cell& cell) { return absl::StrCat(cell.x(), ",", cell.y()); }

std::string FormatTask(const pb::Task& task) {
  return absl::StrJoin(task.goals(), ";",
                       [](std::string* out, const pb::Cell& c) { out->append(FormatCell(c)); });
}

}  // namespace prclient
