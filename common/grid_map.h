// A domain's map: a rectangular grid of wall and free cells.
//
// The text format is one line per row, top row first: '#' is a wall, '.' is a
// free cell. Every row has the same width and the border is all walls, so the
// robot can never leave the map. Cell (x, y) is column x from the left and row
// y from the top, and covers the square [x, x+1) x [y, y+1).
#ifndef POLICY_REUSE_COMMON_GRID_MAP_H_
#define POLICY_REUSE_COMMON_GRID_MAP_H_

#include <cstdint>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"

namespace policy_reuse {

struct Cell {
  int x = 0;
  int y = 0;
  friend bool operator==(const Cell&, const Cell&) = default;
};

class GridMap {
 public:
  // Largest accepted side, so a hostile map cannot exhaust memory.
  static constexpr int kMaxSide = 1024;

  // Parses the text format. Errors name the row and column of the problem:
  // ragged rows, unknown characters, an open border, no free cell.
  static absl::StatusOr<GridMap> Parse(absl::string_view text);

  int width() const { return width_; }
  int height() const { return height_; }
  int num_cells() const { return width_ * height_; }

  bool InBounds(Cell c) const { return c.x >= 0 && c.y >= 0 && c.x < width_ && c.y < height_; }
  // Cells outside the map count as walls.
  bool IsWall(Cell c) const { return !InBounds(c) || wall_[Index(c)] != 0; }
  bool IsWall(int x, int y) const { return IsWall(Cell{x, y}); }

  // The discrete state of a cell: y * width + x.
  int Index(Cell c) const { return c.y * width_ + c.x; }
  Cell CellAt(int index) const { return Cell{index % width_, index / width_}; }

  const std::vector<int>& free_cells() const { return free_cells_; }

  // The text format, one '\n'-terminated line per row.
  std::string ToText() const;

 private:
  GridMap(int width, int height, std::vector<uint8_t> wall);

  int width_;
  int height_;
  std::vector<uint8_t> wall_;  // Bytes, not bits: IsWall is on the hot path.
  std::vector<int> free_cells_;
};

}  // namespace policy_reuse

#endif  // POLICY_REUSE_COMMON_GRID_MAP_H_
