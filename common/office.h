// The built-in office domain of the paper (section 5.1) and its tasks.
//
// The 24x21 map is compiled into the library so that the service and the
// experiments work with no files at all. The tasks are the goal cells of the
// paper's Figure 2 as placed on this map: Omega (the new task) and the four
// past tasks Omega_1..Omega_4.
#ifndef POLICY_REUSE_COMMON_OFFICE_H_
#define POLICY_REUSE_COMMON_OFFICE_H_

#include <vector>

#include "absl/strings/string_view.h"
#include "common/grid_map.h"
#include "common/task.h"

namespace policy_reuse {

// The office map in the text format of GridMap::Parse.
absl::string_view OfficeMapText();

// The parsed office map.
const GridMap& OfficeMap();

// Omega, goal (12, 15): the new task of the paper's experiments.
Task OfficeTaskOmega();

// Omega_1..Omega_4, goals (18, 14), (21, 1), (1, 1), (10, 18); `i` in 1..4.
Task OfficePastTask(int i);

// Omega_1..Omega_4 in order.
std::vector<Task> OfficePastTasks();

}  // namespace policy_reuse

#endif  // POLICY_REUSE_COMMON_OFFICE_H_
