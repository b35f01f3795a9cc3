#include "common/q_table.h"

#include <algorithm>
#include <bit>

namespace policy_reuse {

double QTable::MaxValue(int state) const {
  const double* row = &values_[Offset(state, 0)];
  return std::max(std::max(row[0], row[1]), std::max(row[2], row[3]));
}

uint8_t QTable::GreedyMask(int state) const {
  const double* row = &values_[Offset(state, 0)];
  const double best = MaxValue(state);
  uint8_t mask = 0;
  for (int a = 0; a < kNumActions; ++a) {
    if (row[a] == best) mask |= static_cast<uint8_t>(1u << a);
  }
  return mask;
}

Action ActionFromMask(uint8_t mask, Rng& rng) {
  // Bit counts and lowest bits of 4-bit masks: a table, since without
  // -mpopcnt std::popcount is a library call on this hot path.
  static constexpr uint8_t kCount[16] = {0, 1, 1, 2, 1, 2, 2, 3, 1, 2, 2, 3, 2, 3, 3, 4};
  static constexpr uint8_t kLowest[16] = {0, 0, 1, 0, 2, 0, 1, 0, 3, 0, 1, 0, 2, 0, 1, 0};
  if (mask == 0) mask = 0xF;  // Only NaN rows give no maximum; treat them as all ties.
  const int count = kCount[mask & 0xF];
  if (count == 1) return static_cast<Action>(kLowest[mask & 0xF]);
  int pick = static_cast<int>(UniformIndex(rng, static_cast<uint32_t>(count)));
  for (int a = 0; a < kNumActions; ++a) {
    if ((mask >> a) & 1u) {
      if (pick-- == 0) return static_cast<Action>(a);
    }
  }
  return kNorth;  // Unreachable for a non-zero mask.
}

Action QTable::GreedyAction(int state, Rng& rng) const {
  return ActionFromMask(GreedyMask(state), rng);
}

std::vector<Action> QTable::GreedyActions() const {
  std::vector<Action> actions(num_states_);
  for (int s = 0; s < num_states_; ++s) {
    const uint8_t mask = GreedyMask(s);
    // A NaN row has no maximum; like ActionFromMask, treat it as all ties.
    actions[s] =
        mask == 0 ? kNorth : static_cast<Action>(std::countr_zero(static_cast<unsigned>(mask)));
  }
  return actions;
}

}  // namespace policy_reuse
