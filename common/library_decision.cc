#include "common/library_decision.h"

#include <algorithm>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"

namespace policy_reuse {

absl::string_view LibraryRuleName(LibraryRule rule) {
  switch (rule) {
    case LibraryRule::kAlways:
      return "always";
    case LibraryRule::kNever:
      return "never";
    case LibraryRule::kNovel:
      return "novel";
  }
  return "unknown";
}

absl::StatusOr<LibraryRule> ParseLibraryRule(absl::string_view name) {
  for (const LibraryRule r : {LibraryRule::kAlways, LibraryRule::kNever, LibraryRule::kNovel}) {
    if (LibraryRuleName(r) == name) return r;
  }
  return absl::InvalidArgumentError(
      absl::StrCat("unknown library rule '", name, "'; expected always, never or novel"));
}

absl::Status ValidateLibraryConfig(const LibraryConfig& config) {
  if (!(config.delta >= 0.0 && config.delta <= 1.0)) {
    return absl::InvalidArgumentError(
        absl::StrCat("library delta is ", config.delta, "; it must be in [0, 1]"));
  }
  return absl::OkStatus();
}

LibraryDecision DecideLibrary(const LibraryConfig& config, const std::vector<double>& past_w,
                              double w_omega) {
  LibraryDecision d;
  d.rule = config.rule;
  d.delta = std::clamp(config.delta, 0.0, 1.0);
  d.w_omega = w_omega;
  d.threshold = d.delta * w_omega;
  for (int j = 0; j < static_cast<int>(past_w.size()); ++j) {
    if (d.max_past < 0 || past_w[j] > d.max_past_w) {
      d.max_past = j;
      d.max_past_w = past_w[j];
    }
  }
  const std::string numbers =
      absl::StrFormat("max_j W_j = %.4f%s, delta * W_Omega = %.2f * %.4f = %.4f", d.max_past_w,
                      d.max_past >= 0 ? absl::StrCat(" (candidate ", d.max_past, ")") : " (none)",
                      d.delta, d.w_omega, d.threshold);
  switch (config.rule) {
    case LibraryRule::kAlways:
      d.keep = true;
      d.reason = absl::StrCat("always kept; ", numbers);
      break;
    case LibraryRule::kNever:
      d.keep = false;
      d.reason = absl::StrCat("never kept; ", numbers);
      break;
    case LibraryRule::kNovel:
      d.keep = d.max_past_w < d.threshold;
      d.reason = absl::StrCat(
          d.keep ? "novel, kept: " : "not novel, not kept: ", numbers,
          d.keep ? " (max_j W_j < delta * W_Omega)" : " (max_j W_j >= delta * W_Omega)");
      break;
  }
  return d;
}

LibraryDecision DecideLibraryForRun(const LibraryConfig& config, const MethodRunResult& run,
                                    double w_omega) {
  std::vector<double> past;
  for (const PolicyReport& c : run.candidates) past.push_back(c.w);
  return DecideLibrary(config, past, w_omega >= 0 ? w_omega : run.new_policy.w);
}

}  // namespace policy_reuse
