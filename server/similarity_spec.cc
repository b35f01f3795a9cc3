#include "server/similarity_spec.h"

#include <optional>
#include <string>

#include "absl/strings/str_cat.h"
#include "server/names.h"
#include "server/quote.h"

namespace policy_reuse::server {
namespace {

absl::Status Invalid(absl::string_view field, absl::string_view problem) {
  return absl::InvalidArgumentError(absl::StrCat(field, " ", problem));
}

// The fields only a task job reads: set in a similarity spec, they would be
// silently ignored, so they are refused instead.
absl::Status CheckTaskFieldsUnset(const pb::JobSpec& spec) {
  const std::pair<const char*, bool> fields[] = {
      {"spec.from_scratch", spec.from_scratch()},
      {"spec.total_trials", spec.has_total_trials()},
      {"spec.selection_trials", spec.has_selection_trials()},
      {"spec.reuse_trials", spec.has_reuse_trials()},
      {"spec.policy_id", !spec.policy_id().empty()},
      {"spec.policy_display_name", !spec.policy_display_name().empty()},
      {"spec.policy_labels", !spec.policy_labels().empty()},
      {"spec.method", spec.method() != pb::REUSE_METHOD_UNSPECIFIED},
      {"spec.method_options", spec.has_method_options()},
      {"spec.library", spec.library() != pb::LIBRARY_RULE_UNSPECIFIED},
      {"spec.library_delta", spec.has_library_delta()},
      {"spec.prior_similarity_job", !spec.prior_similarity_job().empty()},
      {"spec.prior_labels", !spec.prior_labels().empty()},
  };
  for (const auto& [field, set] : fields) {
    if (set) return Invalid(field, "must be unset in a similarity job (spec.similarity)");
  }
  return absl::OkStatus();
}

absl::Status CheckCount(absl::string_view field, int64_t value, int64_t hi) {
  if (value < 1 || value > hi) {
    return Invalid(field, absl::StrCat("is ", value, "; it must be in [1, ", hi, "]"));
  }
  return absl::OkStatus();
}

}  // namespace

absl::StatusOr<pb::JobSpec> NormalizeSimilaritySpec(pb::JobSpec spec, Store& store,
                                                    const GridMap& map, const JobLimits& limits) {
  if (auto s = CheckTaskFieldsUnset(spec); !s.ok()) return s;
  spec.clear_prior();  // Output only.
  pb::SimilarityOptions* options = spec.mutable_similarity();
  const SimilarityMatrixConfig defaults;
  if (!options->has_trials()) options->mutable_trials()->set_value(defaults.trials);
  if (!options->has_runs()) options->mutable_runs()->set_value(defaults.runs);
  if (auto s = CheckCount("spec.similarity.trials", options->trials().value(),
                          kMaxSimilarityTrialsPerRun);
      !s.ok())
    return s;
  if (auto s = CheckCount("spec.similarity.runs", options->runs().value(), kMaxSimilarityRuns);
      !s.ok())
    return s;

  const int max_policies = limits.max_similarity_policies;
  if (spec.candidate_policies_size() > max_policies) {
    return Invalid("spec.candidate_policies",
                   absl::StrCat("has ", spec.candidate_policies_size(), " entries; at most ",
                                max_policies, " (prserver --max_similarity_policies)"));
  }
  const std::string domain_id = spec.domain().substr(std::string("domains/").size());
  if (spec.candidate_policies_size() == 0) {
    auto ids = store.PolicyIdsOfDomain(domain_id);
    if (!ids.ok()) return ids.status();
    if (ids->empty()) {
      return Invalid("spec.candidate_policies",
                     absl::StrCat("is empty and ", spec.domain(), " has no policy to measure"));
    }
    if (static_cast<int>(ids->size()) > max_policies) {
      return Invalid(
          "spec.candidate_policies",
          absl::StrCat("is empty and ", spec.domain(), " has ", ids->size(), " policies; at most ",
                       max_policies, " (prserver --max_similarity_policies): name them"));
    }
    for (const std::string& id : *ids) spec.add_candidate_policies(PolicyName(id));
  }
  auto named = FindNamedPolicies(store, spec.candidate_policies(), "spec.candidate_policies");
  if (!named.ok()) return named.status();
  for (size_t i = 0; i < named->size(); ++i) {
    const std::string field = absl::StrCat("spec.candidate_policies[", i, "]");
    const std::optional<pb::Policy>& policy = (*named)[i].policy;
    if (!policy.has_value()) {
      return Invalid(field, absl::StrCat("is ", Quote(spec.candidate_policies(static_cast<int>(i))),
                                         ", which does not exist"));
    }
    if (policy->domain() != spec.domain()) {
      return Invalid(field,
                     absl::StrCat("is ", policy->name(), " of ", policy->domain(), ", not of ",
                                  spec.domain(), "; a matrix is of one domain"));
    }
  }
  const int64_t n = spec.candidate_policies_size();
  const int64_t trials = n * n * options->runs().value() * options->trials().value();
  if (trials > kMaxSimilarityTrials) {
    return Invalid("spec.similarity.trials",
                   absl::StrCat("is ", options->trials().value(), " with ", options->runs().value(),
                                " runs of ", n, " x ", n, " entries: ", trials,
                                " trials in all; at most ", kMaxSimilarityTrials));
  }
  const int64_t memory = EstimateJobMemoryBytes(static_cast<int>(n), map.num_cells());
  if (memory > limits.max_job_memory_bytes) {
    return absl::ResourceExhaustedError(
        absl::StrCat("the job would need about ", memory >> 20, " MiB (", n, " tables of ",
                     map.num_cells(), " states); the limit is ", limits.max_job_memory_bytes >> 20,
                     " MiB (prserver --max_job_memory_bytes): name fewer spec.candidate_policies"));
  }
  if (auto s = ResolveLearningAndSeed(spec); !s.ok()) return s;
  spec.set_skip_library(true);
  return spec;
}

SimilarityMatrixConfig SimilarityConfigOf(const pb::JobSpec& spec) {
  SimilarityMatrixConfig config;
  config.learning = {spec.alpha().value(), spec.gamma().value(), spec.horizon().value()};
  config.psi = spec.psi().value();
  config.upsilon = spec.upsilon().value();
  config.trials = spec.similarity().trials().value();
  config.runs = spec.similarity().runs().value();
  config.seed = spec.seed().value();
  config.threads = 1;
  return config;
}

int64_t SimilarityTrials(const pb::JobSpec& spec) {
  const int64_t n = spec.candidate_policies_size();
  return n * n * spec.similarity().runs().value() * spec.similarity().trials().value();
}

}  // namespace policy_reuse::server
