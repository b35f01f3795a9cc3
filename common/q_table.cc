#include "common/q_table.h"

#include <bit>

namespace policy_reuse {

namespace q_table_internal {

Action PickAmongTies(uint8_t mask, int count, Rng& rng) {
  int pick = static_cast<int>(UniformIndex(rng, static_cast<uint32_t>(count)));
  for (int a = 0; a < kNumActions; ++a) {
    if ((mask >> a) & 1u) {
      if (pick-- == 0) return static_cast<Action>(a);
    }
  }
  return kNorth;  // Unreachable for a mask with `count` bits.
}

}  // namespace q_table_internal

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
