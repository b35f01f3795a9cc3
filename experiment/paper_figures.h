// The experiments of the paper (Figures 1 and 3-6) on the built-in office
// domain, with the paper's parameters: Q-learning with alpha = 0.05,
// gamma = 0.95, trials of at most H = 100 steps, and pi-reuse with psi = 1,
// upsilon = 0.95.
//
// The past policies Pi_1..Pi_4 are not given, so they are learned first to
// convergence on Omega_1..Omega_4 (LearnConvergedPolicy). Everything then
// derives from one seed: results are identical for any thread count.
//
// Typical use:
//   auto past = LearnPastPolicies(options.seed, options.threads);
//   PaperFigures figures(options, *std::move(past));
//   for (int f : options.figures) Figure fig = *figures.Run(f);
//   GainTable table = MakeGainTable(figures.Results(), ...);
#ifndef POLICY_REUSE_EXPERIMENT_PAPER_FIGURES_H_
#define POLICY_REUSE_EXPERIMENT_PAPER_FIGURES_H_

#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "common/environment.h"
#include "common/evaluation.h"
#include "common/experiment.h"
#include "common/q_learning.h"
#include "common/q_table.h"
#include "experiment/figure.h"

namespace policy_reuse {

// The figures that are experiments (Figure 2 is the map of the domain).
inline constexpr int kPaperFigureNumbers[] = {1, 3, 4, 5, 6};

// The paper's Q-learning parameters (section 5.2).
LearningParams PaperLearningParams();
inline constexpr double kPaperPsi = 1.0;
inline constexpr double kPaperUpsilon = 0.95;

// Section 6.3: the two <K_s, K_r> splits of K = 2000 trials. With another
// K, K_r = K - K_s.
inline constexpr int kPaperSelectionTrials[] = {100, 400};

struct PaperOptions {
  int runs = 10;
  uint64_t seed = 1;
  int threads = 0;         // 0: one per core.
  int trials = 2000;       // K, per learning process.
  int test_every = 100;    // Test the Q table every this many trials (0: never).
  int test_trials = 1000;  // Greedy trials per test.
  std::vector<int> figures = {1, 3, 4, 5, 6};
  // Figures 7 and 8 (method_figures.h): re-learn the library once per run.
  bool relearn_library = false;
  // Draw the greedy test steps of figures 3 and 4 as SVGs too (figures 7
  // and 8 always do); off, so the paper figures' files stay as they were.
  bool plot_steps = false;
};

// Figures 7 and 8 (the reuse methods compared, method_figures.h) run too.
// Errors name the option: an unknown figure number, runs < 1, trials < 1,
// negative thread or test counts, or too few trials for Figure 6's K_s.
absl::Status ValidatePaperOptions(const PaperOptions& options);

// The seed LearnConvergedPolicy gets for Pi_i (i in 1..4).
uint64_t PastPolicySeed(uint64_t seed, int i);

// Pi_1..Pi_4 in order, learned in parallel on `threads` threads.
absl::StatusOr<std::vector<QTable>> LearnPastPolicies(uint64_t seed, int threads);

// Greedy tests of Pi_1..Pi_4 on their own tasks Omega_1..Omega_4, a check
// that they are near-optimal as the paper assumes.
std::vector<GreedyTest> TestPastPolicies(const std::vector<QTable>& past, uint64_t seed,
                                         int num_trials = 1000);

// Figure 1: the probabilities of following the past policy, the greedy
// action of the new policy and a random action at steps h = 1..horizon.
Figure MakeFigure1(int horizon = 100, double psi = kPaperPsi, double upsilon = kPaperUpsilon);

class PaperFigures {
 public:
  // `past` holds Pi_1..Pi_4; `options` must be valid.
  PaperFigures(PaperOptions options, std::vector<QTable> past);

  // Computes figure `number` (one of kPaperFigureNumbers). A method shared by
  // several figures (epsilon-greedy from scratch, the reference line of
  // Figures 3, 4 and 6) is computed once; Figure 5 only reads Figure 4's
  // results, computing them first if needed.
  absl::StatusOr<Figure> Run(int number);

  // Every method computed so far, in the order first computed.
  std::vector<const MethodResult*> Results() const;

  const PaperOptions& options() const { return options_; }

 private:
  // Results of `methods` (by name), running only those not yet cached.
  absl::StatusOr<std::vector<const MethodResult*>> Compute(const std::vector<MethodSpec>& methods);
  ExperimentOptions ExperimentOptionsFor() const;

  absl::StatusOr<Figure> Figure3();
  absl::StatusOr<Figure> Figure4();
  absl::StatusOr<Figure> Figure5();
  absl::StatusOr<Figure> Figure6();
  absl::StatusOr<Figure> MethodsFigure(int number);

  PaperOptions options_;
  std::vector<QTable> past_;
  Environment env_;  // The new task, Omega.
  std::map<std::string, std::unique_ptr<MethodResult>> cache_;
  std::vector<const MethodResult*> order_;
  std::vector<std::unique_ptr<MethodResult>> method_figure_results_;
};

}  // namespace policy_reuse

#endif  // POLICY_REUSE_EXPERIMENT_PAPER_FIGURES_H_
