// The second office domain, `office-2006.map` of shared/domains: the same
// 24 x 21 size with fifteen small rooms joined by one-cell doors, the
// domain of the authors' follow-up work on probabilistic policy reuse (as
// re-created in the public cowhi/CBPI repository). Compiled in, like the
// first office (office.h), so experiments and tests need no files.
//
// Its tasks: the new task Omega at (15, 2) and past tasks at (3, 2),
// (3, 18), (20, 18) and (20, 2), the last in the room beside Omega's.
#ifndef POLICY_REUSE_COMMON_OFFICE_2006_H_
#define POLICY_REUSE_COMMON_OFFICE_2006_H_

#include <vector>

#include "absl/strings/string_view.h"
#include "common/grid_map.h"
#include "common/task.h"

namespace policy_reuse {

absl::string_view Office2006MapText();
const GridMap& Office2006Map();

// Omega, goal (15, 2).
Task Office2006TaskOmega();

// The four past tasks, goals (3, 2), (3, 18), (20, 18), (20, 2), in order.
std::vector<Task> Office2006PastTasks();

}  // namespace policy_reuse

#endif  // POLICY_REUSE_COMMON_OFFICE_2006_H_
