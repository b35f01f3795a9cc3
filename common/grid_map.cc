#include "common/grid_map.h"

#include <utility>

#include "absl/strings/str_cat.h"

namespace policy_reuse {

absl::StatusOr<GridMap> GridMap::Parse(absl::string_view text) {
  // One pass over the text with no per-row allocation: a 1024x1024 map is a
  // megabyte, parsed by every CreateDomain, SubmitTask and job start.
  std::vector<absl::string_view> rows;
  for (size_t at = 0; at < text.size();) {
    size_t end = text.find('\n', at);
    if (end == absl::string_view::npos) end = text.size();
    absl::string_view row = text.substr(at, end - at);
    // Tolerate Windows line endings.
    if (!row.empty() && row.back() == '\r') row.remove_suffix(1);
    rows.push_back(row);
    at = end + 1;
  }
  // Tolerate trailing newlines.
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
    const absl::string_view row = rows[y];
    if (static_cast<int>(row.size()) != width) {
      return absl::InvalidArgumentError(absl::StrCat("map row ", y, " has ", row.size(),
                                                     " cells but row 0 has ", width,
                                                     "; all rows must be the same width"));
    }
    uint8_t* out = wall.data() + static_cast<size_t>(y) * width;
    // The common case first, branch-light: every byte '#' or '.'.
    bool known = true;
    uint8_t free_seen = 0;
    for (int x = 0; x < width; ++x) {
      const char ch = row[x];
      known &= (ch == '#') | (ch == '.');
      const uint8_t is_wall = ch == '#';
      out[x] = is_wall;
      free_seen |= is_wall ^ 1;
    }
    const bool border_row = y == 0 || y == height - 1;
    if (!known || (border_row && free_seen) || !out[0] || !out[width - 1]) {
      // Something is wrong in this row: find the first problem, cell by
      // cell, so the message names the same cell as a plain scan would.
      for (int x = 0; x < width; ++x) {
        const char ch = row[x];
        if (ch != '#' && ch != '.') {
          return absl::InvalidArgumentError(
              absl::StrCat("map has unknown character '", std::string(1, ch), "' at column ", x,
                           ", row ", y, "; use '#' for walls and '.' for free cells"));
        }
        const bool on_border = border_row || x == 0 || x == width - 1;
        if (on_border && ch != '#') {
          return absl::InvalidArgumentError(absl::StrCat(
              "map border is open at column ", x, ", row ", y, "; border cells must be walls"));
        }
      }
    }
    any_free |= free_seen != 0;
  }
  if (!any_free) return absl::InvalidArgumentError("map has no free cell");
  return GridMap(width, height, std::move(wall));
}

GridMap::GridMap(int width, int height, std::vector<uint8_t> wall)
    : width_(width), height_(height), wall_(std::move(wall)) {
  size_t free = 0;
  for (const uint8_t w : wall_) free += w == 0;
  free_cells_.reserve(free);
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
