#include "common/task.h"

#include <algorithm>

#include "absl/strings/str_cat.h"

namespace policy_reuse {

absl::Status ValidateTask(const GridMap& map, const Task& task) {
  if (task.goals.empty()) return absl::InvalidArgumentError("task has no goal cell");
  for (size_t i = 0; i < task.goals.size(); ++i) {
    const Cell g = task.goals[i];
    const std::string where = absl::StrCat("goal ", i, " at (", g.x, ", ", g.y, ")");
    if (!map.InBounds(g)) {
      return absl::InvalidArgumentError(
          absl::StrCat(where, " is outside the ", map.width(), "x", map.height(), " map"));
    }
    if (map.IsWall(g)) return absl::InvalidArgumentError(absl::StrCat(where, " is a wall cell"));
    if (std::find(task.goals.begin(), task.goals.begin() + i, g) != task.goals.begin() + i) {
      return absl::InvalidArgumentError(absl::StrCat(where, " is listed twice"));
    }
  }
  if (task.goals.size() >= map.free_cells().size()) {
    return absl::InvalidArgumentError("every free cell is a goal; trials need a start cell");
  }
  return absl::OkStatus();
}

}  // namespace policy_reuse
