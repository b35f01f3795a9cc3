#include "common/similarity_matrix.h"

#include <cmath>

#include "absl/strings/str_cat.h"
#include "common/environment.h"
#include "common/exploration.h"
#include "common/parallel.h"
#include "common/random.h"

namespace policy_reuse {

std::vector<double> SimilarityMatrix::Column(int task) const {
  std::vector<double> column(num_policies);
  for (int i = 0; i < num_policies; ++i) column[i] = at(i, task);
  return column;
}

absl::StatusOr<SimilarityMatrix> ComputeSimilarityMatrix(const GridMap& map,
                                                         const std::vector<Task>& tasks,
                                                         const std::vector<const QTable*>& policies,
                                                         const SimilarityMatrixConfig& config) {
  if (auto s = ValidateLearningParams(config.learning); !s.ok()) return s;
  if (config.trials < 1 || config.trials > kMaxTrials) {
    return absl::InvalidArgumentError(
        absl::StrCat("trials is ", config.trials, "; it must be in [1, ", kMaxTrials, "]"));
  }
  if (config.runs < 1) {
    return absl::InvalidArgumentError(absl::StrCat("runs is ", config.runs, "; it must be >= 1"));
  }
  std::vector<Environment> envs;
  for (size_t j = 0; j < tasks.size(); ++j) {
    auto env = Environment::Create(map, tasks[j]);
    if (!env.ok()) {
      return absl::InvalidArgumentError(absl::StrCat("task ", j, ": ", env.status().message()));
    }
    envs.push_back(*std::move(env));
  }
  for (size_t i = 0; i < policies.size(); ++i) {
    if (policies[i] == nullptr || policies[i]->num_states() != map.num_cells()) {
      return absl::InvalidArgumentError(absl::StrCat("policy ", i, " is not of this domain"));
    }
  }
  StrategySpec spec = PaperStrategy(StrategyKind::kPiReuse);
  spec.psi = config.psi;
  spec.upsilon = config.upsilon;
  if (auto probe = MakeExplorer(spec, policies.empty() ? nullptr : policies[0], map.num_cells());
      !policies.empty() && !probe.ok()) {
    return probe.status();
  }

  SimilarityMatrix m;
  m.num_policies = static_cast<int>(policies.size());
  m.num_tasks = static_cast<int>(tasks.size());
  const int cells = m.num_policies * m.num_tasks;
  std::vector<double> w(static_cast<size_t>(cells) * config.runs);
  ParallelFor(static_cast<int>(w.size()), config.threads, [&](int k) {
    const int cell = k / config.runs;
    const int i = cell / m.num_tasks;
    const int j = cell % m.num_tasks;
    Environment env = envs[j];
    Rng rng = MakeRng(config.seed, static_cast<uint64_t>(k));
    auto result = PiReuse(env, *policies[i], spec, config.learning, config.trials, rng);
    w[k] = result.ok() ? result->average_gain : 0.0;  // Checked above: cannot fail.
  });
  m.mean.assign(cells, 0.0);
  m.stddev.assign(cells, 0.0);
  for (int c = 0; c < cells; ++c) {
    double sum = 0;
    for (int r = 0; r < config.runs; ++r) sum += w[static_cast<size_t>(c) * config.runs + r];
    const double mean = sum / config.runs;
    double ss = 0;
    for (int r = 0; r < config.runs; ++r) {
      const double d = w[static_cast<size_t>(c) * config.runs + r] - mean;
      ss += d * d;
    }
    m.mean[c] = mean;
    m.stddev[c] = config.runs > 1 ? std::sqrt(ss / (config.runs - 1)) : 0.0;
  }
  return m;
}

}  // namespace policy_reuse
