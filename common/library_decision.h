// Whether a newly learned policy joins the library: the rule of PLPR
// (Fernandez & Veloso, "Building a Library of Policies through Policy
// Reuse", 2006).
//
//   always: keep it (the service's behaviour before issue 8);
//   never:  keep nothing;
//   novel:  keep Pi_Omega iff max_j W_j < delta * W_Omega, W_j the reuse
//           gains of the past policies in this job and W_Omega the new
//           policy's own gain: the library already holds a policy that
//           does nearly as well on this task when some W_j reaches that
//           fraction of W_Omega. delta in [0, 1], default 0.5; with no past
//           policy, max_j W_j is 0 and a policy with any gain is kept.
//
// Thread safety: pure functions.
#ifndef POLICY_REUSE_COMMON_LIBRARY_DECISION_H_
#define POLICY_REUSE_COMMON_LIBRARY_DECISION_H_

#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "common/reuse_method.h"

namespace policy_reuse {

enum class LibraryRule { kAlways, kNever, kNovel };

// "always", "never", "novel"; and back (INVALID_ARGUMENT otherwise).
absl::string_view LibraryRuleName(LibraryRule rule);
absl::StatusOr<LibraryRule> ParseLibraryRule(absl::string_view name);

struct LibraryConfig {
  LibraryRule rule = LibraryRule::kAlways;
  double delta = 0.5;  // For kNovel.
};

// INVALID_ARGUMENT naming delta when it is outside [0, 1].
absl::Status ValidateLibraryConfig(const LibraryConfig& config);

// The decision and the numbers it was made on.
struct LibraryDecision {
  bool keep = true;
  LibraryRule rule = LibraryRule::kAlways;
  double delta = 0.5;
  double max_past_w = 0;  // max_j W_j (0 with none).
  int max_past = -1;      // Its index j (earliest on ties), -1 with none.
  double w_omega = 0;
  double threshold = 0;  // delta * W_Omega.
  std::string reason;    // One line, with the numbers.
};

// `past_w` are the W_j, `w_omega` W_Omega. Call ValidateLibraryConfig
// first; a delta outside [0, 1] is clamped.
LibraryDecision DecideLibrary(const LibraryConfig& config, const std::vector<double>& past_w,
                              double w_omega);

// The same from a method's run: W_j are its candidates' reports and W_Omega
// is `w_omega` when given (>= 0, e.g. a greedy test of the learned policy),
// else run.new_policy.w (the mean gain of the episodes Pi_Omega acted in,
// as PLPR uses; table2 has none, so give one).
LibraryDecision DecideLibraryForRun(const LibraryConfig& config, const MethodRunResult& run,
                                    double w_omega = -1);

}  // namespace policy_reuse

#endif  // POLICY_REUSE_COMMON_LIBRARY_DECISION_H_
