// GridMap::Parse on arbitrary text. Beyond not crashing: an accepted map
// satisfies what the header promises (walled border, a free cell, bounded
// size), and its text form parses back to the same map.
#include <cstddef>
#include <cstdint>

#include "common/grid_map.h"
#include "tests/fuzz/fuzz_check.h"

using policy_reuse::GridMap;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const absl::string_view text(reinterpret_cast<const char*>(data), size);
  auto map = GridMap::Parse(text);
  if (!map.ok()) {
    FUZZ_CHECK(!map.status().message().empty());
    return 0;
  }
  FUZZ_CHECK(map->width() >= 3 && map->height() >= 3);
  FUZZ_CHECK(map->width() <= GridMap::kMaxSide && map->height() <= GridMap::kMaxSide);
  FUZZ_CHECK(!map->free_cells().empty());
  for (int x = 0; x < map->width(); ++x) {
    FUZZ_CHECK(map->IsWall(x, 0) && map->IsWall(x, map->height() - 1));
  }
  for (int y = 0; y < map->height(); ++y) {
    FUZZ_CHECK(map->IsWall(0, y) && map->IsWall(map->width() - 1, y));
  }
  for (const int i : map->free_cells()) FUZZ_CHECK(!map->IsWall(map->CellAt(i)));

  const std::string canonical = map->ToText();
  auto again = GridMap::Parse(canonical);
  FUZZ_CHECK(again.ok());
  FUZZ_CHECK(again->width() == map->width() && again->height() == map->height());
  FUZZ_CHECK(again->free_cells() == map->free_cells());
  FUZZ_CHECK(again->ToText() == canonical);
  return 0;
}
