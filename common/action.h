// The four actions of the grid domains: moves North (y - 1), East (x + 1),
// South (y + 1) and West (x - 1).
#ifndef POLICY_REUSE_COMMON_ACTION_H_
#define POLICY_REUSE_COMMON_ACTION_H_

namespace policy_reuse {

enum Action : int { kNorth = 0, kEast = 1, kSouth = 2, kWest = 3 };
inline constexpr int kNumActions = 4;

}  // namespace policy_reuse

#endif  // POLICY_REUSE_COMMON_ACTION_H_
