#include "common/task.h"

#include <vector>

#include "absl/strings/str_cat.h"

namespace policy_reuse {

absl::Status ValidateTask(const GridMap& map, const Task& task) {
  if (task.goals.empty()) return absl::InvalidArgumentError("task has no goal cell");
  // One flag per cell finds a repeated goal in linear time (a search over
  // the earlier goals made 60,000 goals cost seconds of CPU).
  std::vector<bool> seen(static_cast<size_t>(map.num_cells()), false);
  for (size_t i = 0; i < task.goals.size(); ++i) {
    const Cell g = task.goals[i];
    const auto where = [&] { return absl::StrCat("goal ", i, " at (", g.x, ", ", g.y, ")"); };
    if (!map.InBounds(g)) {
      return absl::InvalidArgumentError(
          absl::StrCat(where(), " is outside the ", map.width(), "x", map.height(), " map"));
    }
    if (map.IsWall(g)) return absl::InvalidArgumentError(absl::StrCat(where(), " is a wall cell"));
    const size_t index = static_cast<size_t>(map.Index(g));
    if (seen[index]) return absl::InvalidArgumentError(absl::StrCat(where(), " is listed twice"));
    seen[index] = true;
  }
  if (task.goals.size() >= map.free_cells().size()) {
    return absl::InvalidArgumentError("every free cell is a goal; trials need a start cell");
  }
  return absl::OkStatus();
}

}  // namespace policy_reuse
