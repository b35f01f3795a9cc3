#include "server/validation.h"

#include <algorithm>
#include <cmath>
#include <optional>
#include <set>

#include "absl/random/random.h"
#include "absl/strings/str_cat.h"
#include "common/bandit.h"
#include "common/library_prior.h"
#include "server/names.h"
#include "server/quote.h"
#include "server/similarity_prior.h"
#include "server/similarity_spec.h"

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
    if (ks < num_candidates && spec.method() == pb::REUSE_METHOD_TABLE2) {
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

// The method, its options and the library rule, with the core's defaults.
absl::Status ResolveMethod(pb::JobSpec& spec) {
  if (!pb::ReuseMethod_IsValid(spec.method())) {
    return Invalid("spec.method", absl::StrCat("is ", spec.method(),
                                               "; it must be one of REUSE_METHOD_TABLE2, "
                                               "REUSE_METHOD_PRQ, REUSE_METHOD_BANDIT, "
                                               "REUSE_METHOD_SCRATCH"));
  }
  if (spec.method() == pb::REUSE_METHOD_UNSPECIFIED) {
    spec.set_method(spec.from_scratch() ? pb::REUSE_METHOD_SCRATCH : pb::REUSE_METHOD_TABLE2);
  }
  const bool prq_like =
      spec.method() == pb::REUSE_METHOD_PRQ || spec.method() == pb::REUSE_METHOD_BANDIT;
  if (spec.from_scratch() && spec.method() != pb::REUSE_METHOD_SCRATCH &&
      spec.method() != pb::REUSE_METHOD_TABLE2) {
    return Invalid("spec.from_scratch", absl::StrCat("cannot be set with spec.method ",
                                                     pb::ReuseMethod_Name(spec.method())));
  }
  if (spec.method() == pb::REUSE_METHOD_SCRATCH || spec.from_scratch()) {
    spec.set_method(pb::REUSE_METHOD_SCRATCH);
    spec.set_from_scratch(true);
  }
  if (spec.has_method_options() && !prq_like) {
    return Invalid("spec.method_options", "is only for REUSE_METHOD_PRQ and REUSE_METHOD_BANDIT");
  }
  if (prq_like) {
    const PrqOptions defaults = MethodConfig{}.prq;
    const StrategySpec epsilon = PaperStrategy(StrategyKind::kEpsilonGreedy);
    pb::MethodOptions* o = spec.mutable_method_options();
    if (!pb::OmegaStrategy_IsValid(o->omega_strategy())) {
      return Invalid("spec.method_options.omega_strategy",
                     absl::StrCat("is ", o->omega_strategy(),
                                  "; it must be OMEGA_STRATEGY_GREEDY or "
                                  "OMEGA_STRATEGY_EPSILON_GREEDY"));
    }
    if (o->omega_strategy() == pb::OMEGA_STRATEGY_UNSPECIFIED) {
      o->set_omega_strategy(defaults.omega.kind == StrategyKind::kEpsilonGreedy
                                ? pb::OMEGA_STRATEGY_EPSILON_GREEDY
                                : pb::OMEGA_STRATEGY_GREEDY);
    }
    if (!o->has_tau_initial()) o->mutable_tau_initial()->set_value(defaults.tau.start);
    if (!o->has_tau_step()) o->mutable_tau_step()->set_value(defaults.tau.step);
    if (auto s = CheckRange("spec.method_options.tau_initial", o->tau_initial().value(), -1e6, 1e6);
        !s.ok())
      return s;
    if (auto s = CheckRange("spec.method_options.tau_step", o->tau_step().value(), 0, 1e6); !s.ok())
      return s;
    if (o->omega_strategy() == pb::OMEGA_STRATEGY_EPSILON_GREEDY) {
      if (!o->has_omega_greedy_probability())
        o->mutable_omega_greedy_probability()->set_value(epsilon.epsilon.start);
      if (!o->has_omega_greedy_probability_step())
        o->mutable_omega_greedy_probability_step()->set_value(epsilon.epsilon.step);
      if (auto s = CheckRange("spec.method_options.omega_greedy_probability",
                              o->omega_greedy_probability().value(), 0, 1);
          !s.ok())
        return s;
      if (auto s = CheckRange("spec.method_options.omega_greedy_probability_step",
                              o->omega_greedy_probability_step().value(), 0, 1);
          !s.ok())
        return s;
    } else if (o->has_omega_greedy_probability() || o->has_omega_greedy_probability_step()) {
      return Invalid("spec.method_options.omega_greedy_probability",
                     "is only for OMEGA_STRATEGY_EPSILON_GREEDY");
    }
  }
  if (!pb::LibraryRule_IsValid(spec.library())) {
    return Invalid("spec.library", absl::StrCat("is ", spec.library(),
                                                "; it must be one of LIBRARY_RULE_ALWAYS, "
                                                "LIBRARY_RULE_NEVER, LIBRARY_RULE_NOVEL"));
  }
  if (spec.library() == pb::LIBRARY_RULE_UNSPECIFIED) spec.set_library(pb::LIBRARY_RULE_ALWAYS);
  if (spec.library() == pb::LIBRARY_RULE_NOVEL) {
    if (!spec.has_library_delta()) spec.mutable_library_delta()->set_value(LibraryConfig{}.delta);
    if (auto s = CheckRange("spec.library_delta", spec.library_delta().value(), 0, 1); !s.ok())
      return s;
  } else if (spec.has_library_delta()) {
    return Invalid("spec.library_delta", "is only for LIBRARY_RULE_NOVEL");
  }
  return absl::OkStatus();
}

// Whether n candidates fit the method's budget of K_s selection trials.
bool CandidatesFit(const pb::JobSpec& spec, int n) {
  if (n > kMaxJobCandidates) return false;
  const int ks = spec.selection_trials().value();
  switch (spec.method()) {
    case pb::REUSE_METHOD_BANDIT:
      return BanditMinSelectionTrials(n) <= ks;
    case pb::REUSE_METHOD_PRQ:
      return true;
    default:
      return n <= ks;
  }
}

// Every policy of the domain, as the prior sees it (metadata only).
absl::StatusOr<std::vector<LibraryEntry>> LibraryOf(Store& store, const std::string& domain_id,
                                                    int num_states) {
  std::vector<LibraryEntry> library;
  PolicyFilter filter;
  filter.domain_id = domain_id;
  std::string after;
  do {
    auto page = store.ListPolicies(filter, 1000, after);
    if (!page.ok()) return page.status();
    for (const pb::Policy& p : page->items) {
      LibraryEntry e;
      e.id = p.name();
      e.num_states = p.num_states() > 0 ? p.num_states() : num_states;
      for (const pb::Cell& c : p.task().goals()) e.goals.push_back(Cell{c.x(), c.y()});
      for (const auto& [key, value] : p.labels()) e.labels.push_back(absl::StrCat(key, "=", value));
      library.push_back(std::move(e));
    }
    after = page->next_key;
  } while (!after.empty());
  return library;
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

absl::StatusOr<std::vector<NamedPolicy>> FindNamedPolicies(
    Store& store, const google::protobuf::RepeatedPtrField<std::string>& names,
    absl::string_view field) {
  std::set<std::string> seen;
  std::vector<std::string> ids;
  for (int i = 0; i < names.size(); ++i) {
    const std::string element = absl::StrCat(field, "[", i, "]");
    auto id = ParsePolicyName(element, names.Get(i));
    if (!id.ok()) return id.status();
    if (!seen.insert(*id).second) return Invalid(element, absl::StrCat("repeats policies/", *id));
    ids.push_back(*std::move(id));
  }
  // One read for them all.
  auto policies = store.FindPolicies(ids);
  if (!policies.ok()) {
    return absl::Status(policies.status().code(),
                        absl::StrCat(field, ": ", policies.status().message()));
  }
  std::vector<NamedPolicy> named;
  named.reserve(ids.size());
  for (size_t i = 0; i < ids.size(); ++i) {
    named.push_back({std::move(ids[i]), std::move((*policies)[i])});
  }
  return named;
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
  if (spec.has_similarity()) return NormalizeSimilaritySpec(std::move(spec), store, *map, limits);
  if (auto task = TaskFromProto("spec.task", spec.task(), *map, limits.max_goals); !task.ok())
    return task.status();
  // Checked whether or not the prior ranks, so that a bad name is always
  // refused.
  std::optional<StoredColumn> stored_column;
  const bool latest_similarity = spec.prior_similarity_job() == kLatestSimilarityJob;
  if (latest_similarity) {
    // Resolved now and named in the spec, so the job's ranking does not
    // depend on what runs after it was submitted.
    auto latest = LatestSimilarityJob(store, *domain_id);
    if (!latest.ok()) return latest.status();
    spec.set_prior_similarity_job(*latest);
  }
  if (!spec.prior_similarity_job().empty()) {
    auto task = TaskFromProto("spec.task", spec.task(), *map, limits.max_goals);
    auto column = StoredSimilarityColumn(spec, *task, *map, store);
    if (!column.ok()) return column.status();
    stored_column = *std::move(column);
    if (latest_similarity) {
      stored_column->description =
          absl::StrCat(stored_column->description, "; ", spec.prior_similarity_job(),
                       " is the latest similarity job of the domain");
    }
  }

  if (auto s = ValidateLabels("spec.prior_labels", spec.prior_labels()); !s.ok()) return s;
  spec.clear_prior();  // Output only.
  if (auto s = ResolveMethod(spec); !s.ok()) return s;
  if (spec.from_scratch() && spec.candidate_policies_size() > 0) {
    return Invalid("spec.candidate_policies", "must be empty when spec.from_scratch is set");
  }
  if (spec.candidate_policies_size() > kMaxJobCandidates) {
    return Invalid("spec.candidate_policies",
                   absl::StrCat("has ", spec.candidate_policies_size(), " entries; at most ",
                                kMaxJobCandidates));
  }
  auto named = FindNamedPolicies(store, spec.candidate_policies(), "spec.candidate_policies");
  if (!named.ok()) return named.status();
  for (size_t i = 0; i < named->size(); ++i) {
    const std::string field = absl::StrCat("spec.candidate_policies[", i, "]");
    const NamedPolicy& p = (*named)[i];
    if (!p.policy.has_value())
      return absl::NotFoundError(absl::StrCat(field, ": policies/", p.id, " does not exist"));
    if (p.policy->domain() != spec.domain()) {
      return Invalid(field, absl::StrCat("is ", p.policy->name(), " of ", p.policy->domain(),
                                         ", not of ", spec.domain()));
    }
  }
  if (!spec.from_scratch() && spec.candidate_policies_size() == 0) {
    auto ids = store.PolicyIdsOfDomain(*domain_id);
    if (!ids.ok()) return ids.status();
    // An empty library: learn from scratch, as the algorithm does for n = 0.
    if (ids->empty()) {
      spec.set_from_scratch(true);
      spec.set_method(pb::REUSE_METHOD_SCRATCH);
      spec.clear_method_options();
    }
    if (auto s = ResolveTrials(spec, 0); !s.ok()) return s;
    if (CandidatesFit(spec, static_cast<int>(ids->size()))) {
      for (const std::string& id : *ids) spec.add_candidate_policies(PolicyName(id));
    } else {
      auto library = LibraryOf(store, *domain_id, map->num_cells());
      if (!library.ok()) return library.status();
      // More than the budget fits: the prior's top m, ranked on metadata.
      auto task = TaskFromProto("spec.task", spec.task(), *map, limits.max_goals);
      if (!task.ok()) return task.status();
      if (stored_column) ApplyStoredColumn(*stored_column, *library);
      PriorConfig prior_config;
      // As "key=value", the form LibraryOf gives each entry's labels.
      for (const auto& [key, value] : spec.prior_labels())
        prior_config.labels.push_back(absl::StrCat(key, "=", value));
      std::sort(prior_config.labels.begin(), prior_config.labels.end());  // A stable reason.
      const int m =
          std::min(PriorCandidateCount(MethodConfigOf(spec), prior_config), kMaxJobCandidates);
      auto ranking = RankLibrary(*map, *task, *library, prior_config, m);
      if (!ranking.ok()) return ranking.status();
      pb::LibraryPrior* prior = spec.mutable_prior();
      prior->set_library_size(ranking->library_size);
      prior->set_not_considered(ranking->not_considered + ranking->other_domain);
      prior->set_summary(stored_column
                             ? absl::StrCat(ranking->summary, "; ", stored_column->description)
                             : ranking->summary);
      for (const RankedEntry& r : ranking->considered) {
        const LibraryEntry& e = (*library)[r.entry];
        spec.add_candidate_policies(e.id);
        pb::ConsideredPolicy* c = prior->add_considered();
        c->set_policy(e.id);
        c->set_goal_distance(std::isfinite(r.goal_distance) ? r.goal_distance : -1);
        c->set_labels_matched(r.labels_matched);
        c->set_reason(r.reason);
        if (r.stored_similarity) c->mutable_stored_similarity()->set_value(*r.stored_similarity);
      }
    }
  }
  if (auto s = ResolveTrials(spec, spec.candidate_policies_size()); !s.ok()) return s;
  if (spec.method() == pb::REUSE_METHOD_BANDIT &&
      BanditMinSelectionTrials(spec.candidate_policies_size()) > spec.selection_trials().value()) {
    return Invalid(
        "spec.selection_trials",
        absl::StrCat("(K_s) is ", spec.selection_trials().value(), " but the bandit needs ",
                     BanditMinSelectionTrials(spec.candidate_policies_size()), " for ",
                     spec.candidate_policies_size(), " candidate policies"));
  }
  const int64_t memory = EstimateJobMemoryBytes(spec.candidate_policies_size(), map->num_cells());
  if (memory > limits.max_job_memory_bytes) {
    return absl::ResourceExhaustedError(absl::StrCat(
        "the job would need about ", memory >> 20, " MiB (", spec.candidate_policies_size(),
        " candidate tables of ", map->num_cells(), " states, plus the learned one); the limit is ",
        limits.max_job_memory_bytes >> 20,
        " MiB (prserver --max_job_memory_bytes): name fewer spec.candidate_policies"));
  }

  if (auto s = ResolveLearningAndSeed(spec); !s.ok()) return s;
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

absl::Status ResolveLearningAndSeed(pb::JobSpec& spec) {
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
  return absl::OkStatus();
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

MethodConfig MethodConfigOf(const pb::JobSpec& spec) {
  const PolicyReuseConfig table2 = PolicyReuseConfigOf(spec);
  MethodConfig config;
  switch (spec.method()) {
    case pb::REUSE_METHOD_PRQ:
      config.kind = MethodKind::kPrq;
      break;
    case pb::REUSE_METHOD_BANDIT:
      config.kind = MethodKind::kBandit;
      break;
    case pb::REUSE_METHOD_SCRATCH:
      config.kind = MethodKind::kScratch;
      break;
    default:
      config.kind = MethodKind::kTable2;
  }
  config.learning = table2.learning;
  config.psi = table2.psi;
  config.upsilon = table2.upsilon;
  config.selection_trials = table2.selection_trials;
  config.reuse_trials = table2.reuse_trials;
  if (spec.has_method_options()) {
    const pb::MethodOptions& o = spec.method_options();
    PrqOptions prq = config.prq;
    if (o.has_tau_initial()) prq.tau.start = o.tau_initial().value();
    if (o.has_tau_step()) prq.tau.step = o.tau_step().value();
    if (o.omega_strategy() == pb::OMEGA_STRATEGY_EPSILON_GREEDY) {
      prq.omega = PaperStrategy(StrategyKind::kEpsilonGreedy);
      if (o.has_omega_greedy_probability())
        prq.omega.epsilon.start = o.omega_greedy_probability().value();
      if (o.has_omega_greedy_probability_step())
        prq.omega.epsilon.step = o.omega_greedy_probability_step().value();
    } else if (o.omega_strategy() == pb::OMEGA_STRATEGY_GREEDY) {
      prq.omega = PaperStrategy(StrategyKind::kGreedy);
    }
    config.prq = prq;
    config.bandit.reuse = prq;
  }
  return config;
}

LibraryConfig LibraryConfigOf(const pb::JobSpec& spec) {
  LibraryConfig config;
  switch (spec.library()) {
    case pb::LIBRARY_RULE_NEVER:
      config.rule = LibraryRule::kNever;
      break;
    case pb::LIBRARY_RULE_NOVEL:
      config.rule = LibraryRule::kNovel;
      break;
    default:
      config.rule = LibraryRule::kAlways;
  }
  if (spec.has_library_delta()) config.delta = spec.library_delta().value();
  return config;
}

}  // namespace policy_reuse::server
