// A tabular action-value function Q(s, a) and the greedy policy it implies.
//
// A learned policy is stored as its Q table: the greedy policy is derived
// from it (argmax over actions, ties broken uniformly at random), and unlike
// a bare state->action map the table can keep learning.
#ifndef POLICY_REUSE_COMMON_Q_TABLE_H_
#define POLICY_REUSE_COMMON_Q_TABLE_H_

#include <algorithm>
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

  // These three run on every step of every trial; they are defined below,
  // in the header, so that the trial loop inlines them.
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

namespace q_table_internal {
// Bit counts and lowest bits of 4-bit masks: tables, since without -mpopcnt
// std::popcount is a library call on this hot path.
inline constexpr uint8_t kMaskCount[16] = {0, 1, 1, 2, 1, 2, 2, 3, 1, 2, 2, 3, 2, 3, 3, 4};
inline constexpr uint8_t kMaskLowest[16] = {0, 0, 1, 0, 2, 0, 1, 0, 3, 0, 1, 0, 2, 0, 1, 0};
// One of the `count` (> 1) actions set in `mask`, uniformly: a draw.
Action PickAmongTies(uint8_t mask, int count, Rng& rng);
}  // namespace q_table_internal

// A uniformly random action among those whose bit is set in `mask` (all
// four when `mask` is zero). A single action costs no draw.
inline Action ActionFromMask(uint8_t mask, Rng& rng) {
  if (mask == 0) mask = 0xF;  // Only NaN rows give no maximum; treat them as all ties.
  const int count = q_table_internal::kMaskCount[mask & 0xF];
  if (count == 1) return static_cast<Action>(q_table_internal::kMaskLowest[mask & 0xF]);
  return q_table_internal::PickAmongTies(mask, count, rng);
}

inline double QTable::MaxValue(int state) const {
  const double* row = &values_[Offset(state, 0)];
  return std::max(std::max(row[0], row[1]), std::max(row[2], row[3]));
}

inline uint8_t QTable::GreedyMask(int state) const {
  const double* row = &values_[Offset(state, 0)];
  const double best = std::max(std::max(row[0], row[1]), std::max(row[2], row[3]));
  uint8_t mask = 0;
  for (int a = 0; a < kNumActions; ++a) {
    if (row[a] == best) mask |= static_cast<uint8_t>(1u << a);
  }
  return mask;
}

inline Action QTable::GreedyAction(int state, Rng& rng) const {
  return ActionFromMask(GreedyMask(state), rng);
}

}  // namespace policy_reuse

#endif  // POLICY_REUSE_COMMON_Q_TABLE_H_
