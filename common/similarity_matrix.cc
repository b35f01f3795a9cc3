#include "common/similarity_matrix.h"

#include <cmath>

#include "absl/strings/str_cat.h"
#include "common/parallel.h"
#include "common/random.h"

namespace policy_reuse {

std::vector<double> SimilarityMatrix::Column(int task) const {
  std::vector<double> column(num_policies);
  for (int i = 0; i < num_policies; ++i) column[i] = at(i, task);
  return column;
}

absl::StatusOr<SimilarityMatrixRun> SimilarityMatrixRun::Create(
    const GridMap& map, const std::vector<Task>& tasks, const std::vector<const QTable*>& policies,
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
  return SimilarityMatrixRun(std::move(envs), policies, spec, config);
}

double SimilarityMatrixRun::RunGain(int k, int run) const {
  const int i = k / num_tasks();
  const int j = k % num_tasks();
  Environment env = envs_[j];
  Rng rng = MakeRng(config_.seed, static_cast<uint64_t>(k) * config_.runs + run);
  auto result = PiReuse(env, *policies_[i], strategy_, config_.learning, config_.trials, rng);
  return result.ok() ? result->average_gain : 0.0;  // Checked in Create: cannot fail.
}

SimilarityCell SimilarityMatrixRun::Summarize(const double* w) const {
  const int runs = config_.runs;
  double sum = 0;
  for (int r = 0; r < runs; ++r) sum += w[r];
  SimilarityCell cell;
  cell.mean = sum / runs;
  double ss = 0;
  for (int r = 0; r < runs; ++r) {
    const double d = w[r] - cell.mean;
    ss += d * d;
  }
  cell.stddev = runs > 1 ? std::sqrt(ss / (runs - 1)) : 0.0;
  return cell;
}

SimilarityCell SimilarityMatrixRun::Entry(int k) const {
  std::vector<double> w(config_.runs);
  ParallelFor(config_.runs, config_.threads, [&](int run) { w[run] = RunGain(k, run); });
  return Summarize(w.data());
}

absl::StatusOr<SimilarityMatrix> ComputeSimilarityMatrix(const GridMap& map,
                                                         const std::vector<Task>& tasks,
                                                         const std::vector<const QTable*>& policies,
                                                         const SimilarityMatrixConfig& config) {
  auto run = SimilarityMatrixRun::Create(map, tasks, policies, config);
  if (!run.ok()) return run.status();
  SimilarityMatrix m;
  m.num_policies = run->num_policies();
  m.num_tasks = run->num_tasks();
  const int cells = run->num_entries();
  // Every (entry, run) is one work item, so that few entries still use
  // every thread.
  std::vector<double> w(static_cast<size_t>(cells) * config.runs);
  ParallelFor(static_cast<int>(w.size()), config.threads,
              [&](int k) { w[k] = run->RunGain(k / config.runs, k % config.runs); });
  m.mean.assign(cells, 0.0);
  m.stddev.assign(cells, 0.0);
  for (int c = 0; c < cells; ++c) {
    const SimilarityCell cell = run->Summarize(&w[static_cast<size_t>(c) * config.runs]);
    m.mean[c] = cell.mean;
    m.stddev[c] = cell.stddev;
  }
  return m;
}

}  // namespace policy_reuse
