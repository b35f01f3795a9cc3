#include "common/grid_map.h"

#include <utility>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"

namespace policy_reuse {

absl::StatusOr<GridMap> GridMap::Parse(absl::string_view text) {
  std::vector<absl::string_view> rows = absl::StrSplit(text, '\n');
  // Tolerate a trailing newline and Windows line endings.
  for (auto& row : rows) {
    if (!row.empty() && row.back() == '\r') row.remove_suffix(1);
  }
  while (!rows.empty() && rows.back().empty()) rows.pop_back();
  if (rows.empty()) return absl::InvalidArgumentError("map is empty");
  const int height = static_cast<int>(rows.size());
  const int width = static_cast<int>(rows[0].size());
  if (width < 3 || height < 3) {
    return absl::InvalidArgumentError(
        absl::StrCat("map is ", width, "x", height, "; it must be at least 3x3"));
  }
  if (width > kMaxSide || height > kMaxSide) {
    return absl::InvalidArgumentError(
        absl::StrCat("map is ", width, "x", height, "; neither side may exceed ", kMaxSide));
  }
  std::vector<uint8_t> wall(static_cast<size_t>(width) * height);
  bool any_free = false;
  for (int y = 0; y < height; ++y) {
    if (static_cast<int>(rows[y].size()) != width) {
      return absl::InvalidArgumentError(absl::StrCat("map row ", y, " has ", rows[y].size(),
                                                     " cells but row 0 has ", width,
                                                     "; all rows must be the same width"));
    }
    for (int x = 0; x < width; ++x) {
      const char ch = rows[y][x];
      if (ch != '#' && ch != '.') {
        return absl::InvalidArgumentError(
            absl::StrCat("map has unknown character '", std::string(1, ch), "' at column ", x,
                         ", row ", y, "; use '#' for walls and '.' for free cells"));
      }
      const bool is_wall = ch == '#';
      const bool on_border = x == 0 || y == 0 || x == width - 1 || y == height - 1;
      if (on_border && !is_wall) {
        return absl::InvalidArgumentError(absl::StrCat("map border is open at column ", x, ", row ",
                                                       y, "; border cells must be walls"));
      }
      wall[static_cast<size_t>(y) * width + x] = is_wall ? 1 : 0;
      any_free |= !is_wall;
    }
  }
  if (!any_free) return absl::InvalidArgumentError("map has no free cell");
  return GridMap(width, height, std::move(wall));
}

GridMap::GridMap(int width, int height, std::vector<uint8_t> wall)
    : width_(width), height_(height), wall_(std::move(wall)) {
  for (int i = 0; i < num_cells(); ++i) {
    if (!wall_[i]) free_cells_.push_back(i);
  }
}

std::string GridMap::ToText() const {
  std::string out;
  out.reserve(static_cast<size_t>(width_ + 1) * height_);
  for (int y = 0; y < height_; ++y) {
    for (int x = 0; x < width_; ++x) out.push_back(IsWall(x, y) ? '#' : '.');
    out.push_back('\n');
  }
  return out;
}

}  // namespace policy_reuse
