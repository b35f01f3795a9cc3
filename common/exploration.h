// Exploration strategies: how the learner picks an action in a state.
//
// Each strategy is a small type behind one interface. A strategy may keep
// per-trial state (pi-reuse decays its psi along the trial), so the learner
// calls BeginTrial before the first step of every trial and Choose once per
// step, in order. Parameters and schedules are data (StrategySpec), so the
// service and the experiments configure strategies without code.
//
// Conventions follow the paper (section 5.3): in epsilon-greedy, epsilon is the
// probability of acting *greedily*; Boltzmann's tau multiplies Q, acting as an
// inverse temperature (tau = 0 is uniform, large tau is greedy).
#ifndef POLICY_REUSE_COMMON_EXPLORATION_H_
#define POLICY_REUSE_COMMON_EXPLORATION_H_

#include <memory>
#include <string>

#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "common/environment.h"
#include "common/q_table.h"
#include "common/random.h"

namespace policy_reuse {

// A value that changes linearly from trial to trial: start + step * trial,
// clamped to [min, max].
struct Schedule {
  double start = 0.0;
  double step = 0.0;
  double min = 0.0;
  double max = 1e300;

  double At(int trial) const;
};

enum class StrategyKind { kRandom, kGreedy, kEpsilonGreedy, kBoltzmann, kPiReuse };

absl::string_view StrategyKindName(StrategyKind kind);
absl::StatusOr<StrategyKind> ParseStrategyKind(absl::string_view name);

struct StrategySpec {
  StrategyKind kind = StrategyKind::kEpsilonGreedy;
  // Probability of the greedy action, for kEpsilonGreedy. Paper: 0, +0.0005.
  Schedule epsilon{0.0, 0.0005, 0.0, 1.0};
  // Inverse temperature, for kBoltzmann. Paper: 0, +5.
  Schedule tau{0.0, 5.0, 0.0, 1e300};
  // For kPiReuse (Table 1): psi_1 = psi each trial, psi_{h+1} = psi_h * upsilon.
  double psi = 1.0;
  double upsilon = 0.95;
};

// The paper's settings for each strategy.
StrategySpec PaperStrategy(StrategyKind kind);

// A one-line description, e.g. "epsilon-greedy(0+0.0005/trial)".
std::string DescribeStrategy(const StrategySpec& spec);

class Explorer {
 public:
  virtual ~Explorer() = default;
  // `trial` counts from 0 within the learning process.
  virtual void BeginTrial(int trial) = 0;
  // `q` is the policy being learned.
  virtual Action Choose(const QTable& q, int state, Rng& rng) = 0;
};

// Fails on parameters out of range (probabilities outside [0, 1], a non-finite
// schedule) and when kind is kPiReuse but `past` is null or its size differs
// from the environment's (`num_states`). `past` must outlive the explorer.
absl::StatusOr<std::unique_ptr<Explorer>> MakeExplorer(const StrategySpec& spec,
                                                       const QTable* past = nullptr,
                                                       int num_states = 0);

// The three probabilities of pi-reuse at step h (1-based) of a trial
// (paper, Figure 1): following the past policy, the greedy action of the new
// policy, and a uniformly random action.
struct PiReuseProbabilities {
  double past = 0;
  double greedy = 0;
  double random = 0;
};
PiReuseProbabilities PiReuseProbabilitiesAt(double psi, double upsilon, int h);

}  // namespace policy_reuse

#endif  // POLICY_REUSE_COMMON_EXPLORATION_H_
