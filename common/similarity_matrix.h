// The asymmetric matrix of the paper's reuse gains among library policies:
// entry (i, j) is W of pi-reuse of Pi_i on task Omega_j (equation 5, the
// average gain of `trials` trials of pi-reuse from a fresh Q table, psi and
// upsilon of Table 1), mean and sample standard deviation over `runs`
// independent runs. Row i is what Pi_i is worth to every task, column j
// what every policy is worth to Omega_j: the column of a new task is a
// prior for library_prior.h.
//
// Every (i, j, run) draws from stream (i * tasks + j) * runs + run of the
// seed, so the matrix is the same for any thread count.
//
// Thread safety: runs its work on config.threads threads; the policies are
// borrowed for the call. Errors: INVALID_ARGUMENT when a task is not valid
// on the map, a policy is null or of another size, trials or runs < 1, or
// the learning parameters are out of range.
#ifndef POLICY_REUSE_COMMON_SIMILARITY_MATRIX_H_
#define POLICY_REUSE_COMMON_SIMILARITY_MATRIX_H_

#include <cstdint>
#include <utility>
#include <vector>

#include "absl/status/statusor.h"
#include "common/environment.h"
#include "common/exploration.h"
#include "common/grid_map.h"
#include "common/policy_reuse.h"
#include "common/q_learning.h"
#include "common/q_table.h"
#include "common/task.h"

namespace policy_reuse {

struct SimilarityMatrixConfig {
  LearningParams learning;
  double psi = PolicyReuseConfig{}.psi;
  double upsilon = PolicyReuseConfig{}.upsilon;
  // K per entry: 100 is the paper's Figure 5 (the first 100 trials).
  int trials = 100;
  int runs = 10;
  uint64_t seed = 1;
  int threads = 0;  // 0: one per core.
};

struct SimilarityMatrix {
  int num_policies = 0;
  int num_tasks = 0;
  // Row-major, [i * num_tasks + j].
  std::vector<double> mean;
  std::vector<double> stddev;

  double at(int policy, int task) const { return mean[policy * num_tasks + task]; }
  double stddev_at(int policy, int task) const { return stddev[policy * num_tasks + task]; }
  // Column j: W of every policy on task j.
  std::vector<double> Column(int task) const;
};

absl::StatusOr<SimilarityMatrix> ComputeSimilarityMatrix(const GridMap& map,
                                                         const std::vector<Task>& tasks,
                                                         const std::vector<const QTable*>& policies,
                                                         const SimilarityMatrixConfig& config);

// One entry: W of pi-reuse of a policy on a task, over the runs.
struct SimilarityCell {
  double mean = 0;
  double stddev = 0;
};

// The same matrix an entry at a time, for a caller that reports progress,
// or may stop, between entries (a server's job). Entry k = i * num_tasks +
// j has, bit for bit, the numbers ComputeSimilarityMatrix gives it, for any
// order of calls and any config.threads.
//
// Thread safety: Entry is const and may be called from several threads at
// once. Create validates as ComputeSimilarityMatrix does (same errors); the
// policies stay borrowed and must outlive the object.
class SimilarityMatrixRun {
 public:
  static absl::StatusOr<SimilarityMatrixRun> Create(const GridMap& map,
                                                    const std::vector<Task>& tasks,
                                                    const std::vector<const QTable*>& policies,
                                                    const SimilarityMatrixConfig& config);

  int num_policies() const { return static_cast<int>(policies_.size()); }
  int num_tasks() const { return static_cast<int>(envs_.size()); }
  int num_entries() const { return num_policies() * num_tasks(); }

  // Entry k (row k / num_tasks, column k % num_tasks), its runs on
  // config.threads threads.
  SimilarityCell Entry(int k) const;

 private:
  SimilarityMatrixRun(std::vector<Environment> envs, std::vector<const QTable*> policies,
                      StrategySpec strategy, SimilarityMatrixConfig config)
      : envs_(std::move(envs)),
        policies_(std::move(policies)),
        strategy_(strategy),
        config_(config) {}
  friend absl::StatusOr<SimilarityMatrix> ComputeSimilarityMatrix(const GridMap&,
                                                                  const std::vector<Task>&,
                                                                  const std::vector<const QTable*>&,
                                                                  const SimilarityMatrixConfig&);

  // W of run `run` of entry `k`: stream k * runs + run of the seed.
  double RunGain(int k, int run) const;
  // Mean and sample standard deviation of w[0..runs), summed in order.
  SimilarityCell Summarize(const double* w) const;

  std::vector<Environment> envs_;
  std::vector<const QTable*> policies_;
  StrategySpec strategy_;
  SimilarityMatrixConfig config_;
};

}  // namespace policy_reuse

#endif  // POLICY_REUSE_COMMON_SIMILARITY_MATRIX_H_
