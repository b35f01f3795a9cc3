#include "common/reuse_method.h"

#include <cmath>

#include "absl/strings/str_cat.h"
#include "common/bandit.h"
#include "common/prq.h"
#include "common/scratch_method.h"
#include "common/table2_method.h"

namespace policy_reuse {

namespace {

constexpr MethodKind kAllKinds[] = {MethodKind::kTable2, MethodKind::kPrq, MethodKind::kBandit,
                                    MethodKind::kScratch};

absl::Status CheckPrq(absl::string_view field, const PrqOptions& prq) {
  if (!std::isfinite(prq.tau.start) || !std::isfinite(prq.tau.step) || prq.tau.step < 0) {
    return absl::InvalidArgumentError(
        absl::StrCat(field, ".tau must have a finite start and a finite step >= 0; got start ",
                     prq.tau.start, ", step ", prq.tau.step));
  }
  if (prq.omega.kind != StrategyKind::kGreedy && prq.omega.kind != StrategyKind::kEpsilonGreedy) {
    return absl::InvalidArgumentError(absl::StrCat(
        field, ".omega must be greedy or epsilon-greedy; got ", StrategyKindName(prq.omega.kind)));
  }
  if (auto explorer = MakeExplorer(prq.omega); !explorer.ok()) {
    return absl::InvalidArgumentError(absl::StrCat(field, ".omega: ", explorer.status().message()));
  }
  return absl::OkStatus();
}

}  // namespace

absl::string_view MethodKindName(MethodKind kind) {
  switch (kind) {
    case MethodKind::kTable2:
      return "table2";
    case MethodKind::kPrq:
      return "prq";
    case MethodKind::kBandit:
      return "bandit";
    case MethodKind::kScratch:
      return "scratch";
  }
  return "unknown";
}

absl::StatusOr<MethodKind> ParseMethodKind(absl::string_view name) {
  for (const MethodKind k : kAllKinds) {
    if (MethodKindName(k) == name) return k;
  }
  return absl::InvalidArgumentError(
      absl::StrCat("unknown method '", name, "'; expected table2, prq, bandit or scratch"));
}

absl::string_view MethodPhaseName(MethodPhase phase) {
  switch (phase) {
    case MethodPhase::kSelection:
      return "selection";
    case MethodPhase::kReuse:
      return "reuse";
    case MethodPhase::kScratch:
      return "scratch";
  }
  return "unknown";
}

PolicyReuseConfig Table2Config(const MethodConfig& config) {
  PolicyReuseConfig c;
  c.learning = config.learning;
  c.psi = config.psi;
  c.upsilon = config.upsilon;
  c.selection_trials = config.selection_trials;
  c.reuse_trials = config.reuse_trials;
  c.scratch_strategy = config.scratch_strategy;
  return c;
}

absl::Status ValidateMethodConfig(const MethodConfig& config) {
  // The fields table2 has are checked as table2 checks them (no candidate:
  // the candidate count is checked by each Run).
  if (auto s = ValidatePolicyReuse(Table2Config(config), 0, 1); !s.ok()) return s;
  if (auto explorer = MakeExplorer(config.scratch_strategy); !explorer.ok()) {
    return absl::InvalidArgumentError(
        absl::StrCat("scratch_strategy: ", explorer.status().message()));
  }
  if (config.scratch_strategy.kind == StrategyKind::kPiReuse) {
    return absl::InvalidArgumentError("scratch_strategy cannot be pi-reuse");
  }
  if (auto s = CheckPrq("prq", config.prq); !s.ok()) return s;
  if (auto s = CheckPrq("bandit.reuse", config.bandit.reuse); !s.ok()) return s;
  return absl::OkStatus();
}

absl::Status CheckCandidates(const Environment& env, const std::vector<const QTable*>& candidates) {
  if (candidates.size() > static_cast<size_t>(kMaxCandidates)) {
    return absl::InvalidArgumentError(
        absl::StrCat(candidates.size(), " candidates; at most ", kMaxCandidates, " are allowed"));
  }
  for (size_t i = 0; i < candidates.size(); ++i) {
    if (candidates[i] == nullptr || candidates[i]->num_states() != env.num_states()) {
      return absl::InvalidArgumentError(
          absl::StrCat("candidate ", i, " has ", candidates[i] ? candidates[i]->num_states() : 0,
                       " states but the domain has ", env.num_states()));
    }
  }
  return absl::OkStatus();
}

absl::StatusOr<std::unique_ptr<ReuseMethod>> MakeMethod(const MethodConfig& config) {
  if (auto s = ValidateMethodConfig(config); !s.ok()) return s;
  switch (config.kind) {
    case MethodKind::kTable2:
      return std::make_unique<Table2Method>(config);
    case MethodKind::kPrq:
      return std::make_unique<PrqMethod>(config);
    case MethodKind::kBandit:
      return std::make_unique<BanditMethod>(config);
    case MethodKind::kScratch:
      return std::make_unique<ScratchMethod>(config);
  }
  return absl::InvalidArgumentError("unknown method kind");
}

}  // namespace policy_reuse
