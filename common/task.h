// A task on a domain: its reward function.
//
// Following the paper (section 3), a task keeps the domain's states, actions
// and dynamics and only changes the reward: entering one of the task's goal
// cells gives reward 1 and ends the trial (goals are absorbing); every other
// step gives 0.
#ifndef POLICY_REUSE_COMMON_TASK_H_
#define POLICY_REUSE_COMMON_TASK_H_

#include <string>
#include <vector>

#include "absl/status/status.h"
#include "common/grid_map.h"

namespace policy_reuse {

struct Task {
  std::string name;
  std::vector<Cell> goals;
};

// OK when the task has at least one goal, every goal is a free cell of `map`,
// no goal repeats, and at least one free cell is not a goal (trials need a
// start). Errors name the offending goal by index and coordinates.
absl::Status ValidateTask(const GridMap& map, const Task& task);

}  // namespace policy_reuse

#endif  // POLICY_REUSE_COMMON_TASK_H_
