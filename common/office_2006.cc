#include "common/office_2006.h"

#include <cstdlib>

#include "absl/strings/str_cat.h"

namespace policy_reuse {

absl::string_view Office2006MapText() {
  return "########################\n"
         "#.....#.....#....#.....#\n"
         "#.....#.....#..........#\n"
         "#.....#.....#....#.....#\n"
         "#####.###.###.##########\n"
         "#...#..............#...#\n"
         "#...#..................#\n"
         "#...#..###.######..#...#\n"
         "#......#........#..#####\n"
         "#####..#........#..#...#\n"
         "#...#..##########..#...#\n"
         "#......#...#....#..#...#\n"
         "#...#..#...#.......#...#\n"
         "#####..##.#######..##.##\n"
         "#......................#\n"
         "#......................#\n"
         "##.####.#######.########\n"
         "#....#......#....#.....#\n"
         "#....#......#..........#\n"
         "#....#......#....#.....#\n"
         "########################\n";
}

const GridMap& Office2006Map() {
  static const GridMap* const map = [] {
    auto parsed = GridMap::Parse(Office2006MapText());
    if (!parsed.ok()) std::abort();  // The built-in map is a constant; tests cover it.
    return new GridMap(*std::move(parsed));
  }();
  return *map;
}

Task Office2006TaskOmega() { return Task{"omega", {Cell{15, 2}}}; }

std::vector<Task> Office2006PastTasks() {
  static constexpr Cell kGoals[] = {{3, 2}, {3, 18}, {20, 18}, {20, 2}};
  std::vector<Task> tasks;
  tasks.reserve(4);
  for (int i = 0; i < 4; ++i) tasks.push_back(Task{absl::StrCat("omega", i + 1), {kGoals[i]}});
  return tasks;
}

}  // namespace policy_reuse
