// A tabular action-value function Q(s, a) and the greedy policy it implies.
//
// A learned policy is stored as its Q table: the greedy policy is derived
// from it (argmax over actions, ties broken uniformly at random), and unlike
// a bare state->action map the table can keep learning.
#ifndef POLICY_REUSE_COMMON_Q_TABLE_H_
#define POLICY_REUSE_COMMON_Q_TABLE_H_

#include <cstdint>
#include <vector>

#include "common/action.h"
#include "common/random.h"

namespace policy_reuse {

class QTable {
 public:
  QTable() = default;
  // All values start at `initial`.
  explicit QTable(int num_states, double initial = 0.0)
      : num_states_(num_states), values_(static_cast<size_t>(num_states) * kNumActions, initial) {}

  int num_states() const { return num_states_; }
  double& at(int state, int action) { return values_[Offset(state, action)]; }
  double at(int state, int action) const { return values_[Offset(state, action)]; }
  const std::vector<double>& values() const { return values_; }
  std::vector<double>& mutable_values() { return values_; }

  double MaxValue(int state) const;

  // Bit a is set when action a attains the maximum of Q(state, .).
  uint8_t GreedyMask(int state) const;

  // An action of maximal value, ties broken uniformly at random.
  Action GreedyAction(int state, Rng& rng) const;

  // The deterministic greedy action map (lowest-numbered action on ties),
  // for display and export.
  std::vector<Action> GreedyActions() const;

  friend bool operator==(const QTable&, const QTable&) = default;

 private:
  size_t Offset(int state, int action) const {
    return static_cast<size_t>(state) * kNumActions + action;
  }

  int num_states_ = 0;
  std::vector<double> values_;
};

// A uniformly random action among those whose bit is set in `mask` (all
// four when `mask` is zero).
Action ActionFromMask(uint8_t mask, Rng& rng);

}  // namespace policy_reuse

#endif  // POLICY_REUSE_COMMON_Q_TABLE_H_
