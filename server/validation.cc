#include "server/validation.h"

#include <cmath>
#include <set>

#include "absl/random/random.h"
#include "absl/strings/str_cat.h"
#include "server/names.h"
#include "server/quote.h"

namespace policy_reuse::server {
namespace {

absl::Status Invalid(absl::string_view field, absl::string_view problem) {
  return absl::InvalidArgumentError(absl::StrCat(field, " ", problem));
}

absl::Status CheckRange(absl::string_view field, double value, double lo, double hi,
                        bool lo_open = false) {
  const bool ok = std::isfinite(value) && (lo_open ? value > lo : value >= lo) && value <= hi;
  if (!ok) {
    return Invalid(field, absl::StrCat("is ", value, "; it must be in ", lo_open ? "(" : "[", lo,
                                       ", ", hi, "]"));
  }
  return absl::OkStatus();
}

// K = K_s + K_r from any two of them (or fewer, with the paper's defaults:
// the core's K_s and K_r).
absl::Status ResolveTrials(pb::JobSpec& spec, int num_candidates) {
  const PolicyReuseConfig defaults;
  const int64_t default_ks = defaults.selection_trials;
  const int64_t default_k = defaults.selection_trials + defaults.reuse_trials;
  for (const auto& [field, has, value] :
       {std::tuple{"spec.total_trials", spec.has_total_trials(), spec.total_trials().value()},
        std::tuple{"spec.selection_trials", spec.has_selection_trials(),
                   spec.selection_trials().value()},
        std::tuple{"spec.reuse_trials", spec.has_reuse_trials(), spec.reuse_trials().value()}}) {
    if (has && (value < 0 || value > kMaxJobTrials)) {
      return Invalid(field, absl::StrCat("is ", value, "; it must be in [0, ", kMaxJobTrials, "]"));
    }
  }
  if (spec.from_scratch()) {
    if (spec.has_selection_trials() && spec.selection_trials().value() != 0) {
      return Invalid("spec.selection_trials", "must be 0 or unset when spec.from_scratch is set");
    }
    const int k = spec.has_total_trials() ? spec.total_trials().value()
                                          : (spec.has_reuse_trials() ? spec.reuse_trials().value()
                                                                     : static_cast<int>(default_k));
    if (spec.has_reuse_trials() && spec.reuse_trials().value() != k) {
      return Invalid("spec.reuse_trials",
                     "must equal spec.total_trials when learning from scratch");
    }
    spec.mutable_total_trials()->set_value(k);
    spec.mutable_selection_trials()->set_value(0);
    spec.mutable_reuse_trials()->set_value(k);
  } else {
    int64_t k = spec.total_trials().value(), ks = spec.selection_trials().value(),
            kr = spec.reuse_trials().value();
    const bool has_k = spec.has_total_trials(), has_s = spec.has_selection_trials(),
               has_r = spec.has_reuse_trials();
    if (has_k && has_s && has_r) {
      if (k != ks + kr) {
        return Invalid("spec.total_trials",
                       absl::StrCat("is ", k, " but selection_trials + reuse_trials is ", ks + kr));
      }
    } else if (has_k && has_s) {
      kr = k - ks;
    } else if (has_k && has_r) {
      ks = k - kr;
    } else if (has_s && has_r) {
      k = ks + kr;
    } else if (has_k) {
      ks = std::min(default_ks, k);
      kr = k - ks;
    } else if (has_s) {
      k = default_k;
      kr = k - ks;
    } else if (has_r) {
      ks = default_ks;
      k = ks + kr;
    } else {
      k = default_k, ks = default_ks, kr = k - ks;
    }
    if (ks < 0 || kr < 0) {
      return Invalid("spec.selection_trials",
                     absl::StrCat("is ", ks, " and reuse_trials is ", kr,
                                  "; both must be non-negative and add up to total_trials ", k));
    }
    if (k > kMaxJobTrials) {
      return Invalid("spec.total_trials",
                     absl::StrCat("is ", k, "; at most ", kMaxJobTrials, " trials are allowed"));
    }
    if (ks < num_candidates) {
      return Invalid("spec.selection_trials",
                     absl::StrCat("(K_s) is ", ks, " but there are ", num_candidates,
                                  " candidate policies; each needs at least one trial"));
    }
    spec.mutable_total_trials()->set_value(static_cast<int32_t>(k));
    spec.mutable_selection_trials()->set_value(static_cast<int32_t>(ks));
    spec.mutable_reuse_trials()->set_value(static_cast<int32_t>(kr));
  }
  if (spec.total_trials().value() < 1) return Invalid("spec.total_trials", "must be at least 1");
  return absl::OkStatus();
}

}  // namespace

int64_t EstimateJobMemoryBytes(int num_candidates, int num_states) {
  const int64_t table = int64_t{num_states} * kNumActions * static_cast<int64_t>(sizeof(double));
  return (int64_t{num_candidates} + 4) * table;
}

absl::Status CheckGoalCount(absl::string_view field, const pb::Task& task, int max_goals) {
  if (task.goals_size() > max_goals) {
    return Invalid(absl::StrCat(field, ".goals"),
                   absl::StrCat("has ", task.goals_size(), " goals; at most ", max_goals,
                                " are allowed (prserver --max_goals)"));
  }
  return absl::OkStatus();
}

absl::StatusOr<Task> TaskFromProto(absl::string_view field, const pb::Task& task,
                                   const GridMap& map, int max_goals) {
  if (task.goals().empty()) return Invalid(absl::StrCat(field, ".goals"), "must not be empty");
  if (auto s = CheckGoalCount(field, task, max_goals); !s.ok()) return s;
  if (task.goals_size() > map.num_cells()) {
    return Invalid(absl::StrCat(field, ".goals"), "has more goals than the map has cells");
  }
  Task out;
  for (const pb::Cell& c : task.goals()) out.goals.push_back(Cell{c.x(), c.y()});
  if (absl::Status s = ValidateTask(map, out); !s.ok()) {
    return absl::InvalidArgumentError(absl::StrCat(field, ": ", s.message()));
  }
  return out;
}

absl::Status ValidateLabels(absl::string_view field,
                            const google::protobuf::Map<std::string, std::string>& labels) {
  if (labels.size() > kMaxLabels) {
    return Invalid(field, absl::StrCat("has ", labels.size(), " labels; at most ", kMaxLabels));
  }
  for (const auto& [key, value] : labels) {
    bool ok = !key.empty() && key.size() <= 63;
    for (const char c : key) {
      ok = ok &&
           ((c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '_' || c == '-' || c == '.');
    }
    if (!ok) {
      return Invalid(field, absl::StrCat("has key ", Quote(key),
                                         "; keys are 1-63 characters of a-z, 0-9, '_', '-', '.'"));
    }
    if (value.size() > 255) {
      return Invalid(field, absl::StrCat("value of ", Quote(key), " is longer than 255 bytes"));
    }
  }
  return absl::OkStatus();
}

absl::StatusOr<QTable> QTableFromProto(absl::string_view field, const pb::QTable& table,
                                       int expected_states) {
  if (table.num_states() != expected_states) {
    return Invalid(absl::StrCat(field, ".num_states"),
                   absl::StrCat("is ", table.num_states(), " but the domain has ", expected_states,
                                " states"));
  }
  const int64_t expected_values = static_cast<int64_t>(expected_states) * kNumActions;
  if (table.values_size() != expected_values) {
    return Invalid(absl::StrCat(field, ".values"),
                   absl::StrCat("has ", table.values_size(), " values; expected ", expected_values,
                                " (num_states x 4)"));
  }
  QTable q(expected_states);
  for (int i = 0; i < table.values_size(); ++i) {
    if (!std::isfinite(table.values(i))) {
      return Invalid(absl::StrCat(field, ".values[", i, "]"), "is not a finite number");
    }
    q.mutable_values()[i] = table.values(i);
  }
  return q;
}

absl::StatusOr<pb::JobSpec> NormalizeJobSpec(const pb::JobSpec& in, Store& store,
                                             const JobLimits& limits) {
  // Before anything that costs per goal, the copy of the spec included.
  if (auto s = CheckGoalCount("spec.task", in.task(), limits.max_goals); !s.ok()) return s;
  pb::JobSpec spec = in;
  auto domain_id = ParseDomainName("spec.domain", spec.domain());
  if (!domain_id.ok()) return domain_id.status();
  auto domain = store.GetDomain(*domain_id);
  if (!domain.ok()) {
    return absl::Status(domain.status().code(),
                        absl::StrCat("spec.domain: ", domain.status().message()));
  }
  auto map = GridMap::Parse(domain->map_text());
  if (!map.ok())
    return absl::DataLossError(absl::StrCat("stored map of ", spec.domain(), " is invalid"));
  if (auto task = TaskFromProto("spec.task", spec.task(), *map, limits.max_goals); !task.ok())
    return task.status();

  if (spec.from_scratch() && spec.candidate_policies_size() > 0) {
    return Invalid("spec.candidate_policies", "must be empty when spec.from_scratch is set");
  }
  if (spec.candidate_policies_size() > kMaxJobCandidates) {
    return Invalid("spec.candidate_policies",
                   absl::StrCat("has ", spec.candidate_policies_size(), " entries; at most ",
                                kMaxJobCandidates));
  }
  std::set<std::string> seen;
  for (int i = 0; i < spec.candidate_policies_size(); ++i) {
    const std::string field = absl::StrCat("spec.candidate_policies[", i, "]");
    auto id = ParsePolicyName(field, spec.candidate_policies(i));
    if (!id.ok()) return id.status();
    if (!seen.insert(*id).second) return Invalid(field, absl::StrCat("repeats policies/", *id));
    auto policy = store.GetPolicy(*id);
    if (!policy.ok())
      return absl::Status(policy.status().code(),
                          absl::StrCat(field, ": ", policy.status().message()));
    if (policy->domain() != spec.domain()) {
      return Invalid(field, absl::StrCat("is ", policy->name(), " of ", policy->domain(),
                                         ", not of ", spec.domain()));
    }
  }
  if (!spec.from_scratch() && spec.candidate_policies_size() == 0) {
    auto ids = store.PolicyIdsOfDomain(*domain_id);
    if (!ids.ok()) return ids.status();
    if (static_cast<int>(ids->size()) > kMaxJobCandidates) ids->resize(kMaxJobCandidates);
    for (const std::string& id : *ids) spec.add_candidate_policies(PolicyName(id));
    // An empty library: learn from scratch, as the algorithm does for n = 0.
    if (ids->empty()) spec.set_from_scratch(true);
  }
  if (auto s = ResolveTrials(spec, spec.candidate_policies_size()); !s.ok()) return s;
  const int64_t memory = EstimateJobMemoryBytes(spec.candidate_policies_size(), map->num_cells());
  if (memory > limits.max_job_memory_bytes) {
    return absl::ResourceExhaustedError(absl::StrCat(
        "the job would need about ", memory >> 20, " MiB (", spec.candidate_policies_size(),
        " candidate tables of ", map->num_cells(), " states, plus the learned one); the limit is ",
        limits.max_job_memory_bytes >> 20,
        " MiB (prserver --max_job_memory_bytes): name fewer spec.candidate_policies"));
  }

  // The paper's values, from the core's own defaults.
  const PolicyReuseConfig defaults;
  if (!spec.has_alpha()) spec.mutable_alpha()->set_value(defaults.learning.alpha);
  if (!spec.has_gamma()) spec.mutable_gamma()->set_value(defaults.learning.gamma);
  if (!spec.has_horizon()) spec.mutable_horizon()->set_value(defaults.learning.horizon);
  if (!spec.has_psi()) spec.mutable_psi()->set_value(defaults.psi);
  if (!spec.has_upsilon()) spec.mutable_upsilon()->set_value(defaults.upsilon);
  if (auto s = CheckRange("spec.alpha", spec.alpha().value(), 0, 1, /*lo_open=*/true); !s.ok())
    return s;
  if (auto s = CheckRange("spec.gamma", spec.gamma().value(), 0, 1); !s.ok()) return s;
  if (auto s = CheckRange("spec.psi", spec.psi().value(), 0, 1); !s.ok()) return s;
  if (auto s = CheckRange("spec.upsilon", spec.upsilon().value(), 0, 1); !s.ok()) return s;
  if (spec.horizon().value() < 1 || spec.horizon().value() > kMaxJobHorizon) {
    return Invalid("spec.horizon", absl::StrCat("is ", spec.horizon().value(),
                                                "; it must be in [1, ", kMaxJobHorizon, "]"));
  }
  if (!spec.has_seed()) {
    absl::BitGen gen;
    spec.mutable_seed()->set_value(absl::Uniform<uint64_t>(gen));
  }
  // Whether the id is free is decided when the job is stored, atomically
  // with reserving it (Store::InsertJob).
  if (!spec.policy_id().empty()) {
    if (auto s = ValidateId("spec.policy_id", spec.policy_id()); !s.ok()) return s;
  }
  if (spec.policy_display_name().size() > 256) {
    return Invalid("spec.policy_display_name", "is longer than 256 bytes");
  }
  if (auto s = ValidateLabels("spec.policy_labels", spec.policy_labels()); !s.ok()) return s;
  return spec;
}

PolicyReuseConfig PolicyReuseConfigOf(const pb::JobSpec& spec) {
  PolicyReuseConfig config;
  config.learning = {spec.alpha().value(), spec.gamma().value(), spec.horizon().value()};
  config.psi = spec.psi().value();
  config.upsilon = spec.upsilon().value();
  config.selection_trials = spec.selection_trials().value();
  config.reuse_trials = spec.reuse_trials().value();
  return config;
}

}  // namespace policy_reuse::server
