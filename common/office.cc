#include "common/office.h"

#include <cstdlib>

#include "absl/strings/str_cat.h"

namespace policy_reuse {

absl::string_view OfficeMapText() {
  return "########################\n"
         "#.......#.......#......#\n"
         "#.......#.......#......#\n"
         "#.......#.......#......#\n"
         "#...............#......#\n"
         "#.......#..............#\n"
         "#.......#.......#......#\n"
         "#.......#.......#......#\n"
         "###.#########.#######.##\n"
         "#......................#\n"
         "#......................#\n"
         "#####.########.#####.###\n"
         "#.......#.......#......#\n"
         "#.......#.......#......#\n"
         "#.......#.......#......#\n"
         "#.......#..............#\n"
         "#.......#.......#......#\n"
         "#.......#.......#......#\n"
         "#.......#.......#......#\n"
         "#.......#.......#......#\n"
         "########################\n";
}

const GridMap& OfficeMap() {
  static const GridMap* const map = [] {
    auto parsed = GridMap::Parse(OfficeMapText());
    if (!parsed.ok()) std::abort();  // The built-in map is a constant; tests cover it.
    return new GridMap(*std::move(parsed));
  }();
  return *map;
}

Task OfficeTaskOmega() { return Task{"omega", {Cell{12, 15}}}; }

Task OfficePastTask(int i) {
  static constexpr Cell kGoals[] = {{18, 14}, {21, 1}, {1, 1}, {10, 18}};
  if (i < 1 || i > 4) std::abort();
  return Task{absl::StrCat("omega", i), {kGoals[i - 1]}};
}

std::vector<Task> OfficePastTasks() {
  return {OfficePastTask(1), OfficePastTask(2), OfficePastTask(3), OfficePastTask(4)};
}

}  // namespace policy_reuse
