#include "common/environment.h"

#include <algorithm>
#include <array>
#include <bit>
#include <cmath>
#include <cstdint>
#include <utility>

#include "absl/strings/str_cat.h"

namespace policy_reuse {
namespace {

constexpr double kDx[kNumActions] = {0, 1, 0, -1};
constexpr double kDy[kNumActions] = {-1, 0, 1, 0};

// The neighbourhood of Environment::walls_near_: cells (cx + dx, cy + dy)
// for dx, dy in [-kReach, kReach], bit kSide * (dy + kReach) + (dx + kReach).
constexpr int kReach = 2;
constexpr int kSide = 2 * kReach + 1;
static_assert(kSide * kSide <= 32);

// kColumns[lo][hi]: the bits of columns lo..hi (0-based in the
// neighbourhood) of its first row; kRows[lo][hi]: the first bit of each of
// rows lo..hi. Their product is the rectangle of columns lo..hi by rows
// lo..hi (no carries: each row's bits stay within its kSide bits).
using SpanTable = std::array<std::array<uint32_t, kSide>, kSide>;
constexpr SpanTable MakeSpans(int stride) {
  SpanTable t{};
  for (int lo = 0; lo < kSide; ++lo) {
    for (int hi = lo; hi < kSide; ++hi) {
      for (int i = lo; i <= hi; ++i) t[lo][hi] |= uint32_t{1} << (stride * i);
    }
  }
  return t;
}
constexpr SpanTable kColumns = MakeSpans(1);
constexpr SpanTable kRows = MakeSpans(kSide);

// Exact floor of a double well inside int's range, without std::floor: on
// x86-64 before SSE4.1 there is no rounding instruction, so this is a
// truncating conversion and a compare. `exact` says whether v is an integer
// (the same conversion answers it).
struct Floor {
  explicit Floor(double v) {
    const int t = static_cast<int>(v);
    const auto back = static_cast<double>(t);
    value = t - (v < back ? 1 : 0);
    exact = v == back;
  }
  int value;
  bool exact;
};

}  // namespace

bool SegmentTouchesCell(Position a, Position b, Cell c) {
  // Liang-Barsky clipping of the segment against the closed square.
  const double dx = b.x - a.x;
  const double dy = b.y - a.y;
  double t0 = 0.0;
  double t1 = 1.0;
  const double p[4] = {-dx, dx, -dy, dy};
  const double q[4] = {a.x - c.x, c.x + 1.0 - a.x, a.y - c.y, c.y + 1.0 - a.y};
  for (int i = 0; i < 4; ++i) {
    if (p[i] == 0.0) {
      if (q[i] < 0.0) return false;  // Parallel and outside this slab.
      continue;
    }
    const double t = q[i] / p[i];
    if (p[i] < 0.0) {
      t0 = std::max(t0, t);
    } else {
      t1 = std::min(t1, t);
    }
    if (t0 > t1) return false;
  }
  return true;
}

absl::StatusOr<Environment> Environment::Create(const GridMap& map, const Task& task,
                                                Dynamics dynamics) {
  if (absl::Status s = ValidateTask(map, task); !s.ok()) return s;
  if (!(dynamics.step_size > 0.0 && dynamics.step_size <= 1.0)) {
    return absl::InvalidArgumentError(
        absl::StrCat("step_size ", dynamics.step_size, " must be in (0, 1]"));
  }
  if (!(dynamics.noise >= 0.0 && dynamics.noise < 0.5)) {
    return absl::InvalidArgumentError(
        absl::StrCat("noise ", dynamics.noise, " must be in [0, 0.5)"));
  }
  std::vector<uint8_t> goal(map.num_cells(), 0);
  for (const Cell g : task.goals) goal[map.Index(g)] = 1;
  std::vector<int> starts;
  for (const int cell : map.free_cells()) {
    if (!goal[cell]) starts.push_back(cell);
  }
  return Environment(map, std::move(goal), std::move(starts), dynamics);
}

Environment::Environment(const GridMap& map, std::vector<uint8_t> goal,
                         std::vector<int> start_cells, Dynamics dynamics)
    : map_(map),
      goal_(std::move(goal)),
      start_cells_(std::move(start_cells)),
      walls_near_(map_.num_cells(), ~uint32_t{0}),
      dynamics_(dynamics) {
  for (const int cell : map_.free_cells()) {
    const Cell c = map_.CellAt(cell);
    uint32_t bits = 0;
    for (int dy = -kReach; dy <= kReach; ++dy) {
      for (int dx = -kReach; dx <= kReach; ++dx) {
        if (map_.IsWall(c.x + dx, c.y + dy)) {
          bits |= uint32_t{1} << (kSide * (dy + kReach) + (dx + kReach));
        }
      }
    }
    walls_near_[cell] = bits;
  }
  const Cell c = map_.CellAt(start_cells_.front());
  position_ = {c.x + 0.5, c.y + 0.5};
}

int Environment::StateOf(Position p) const {
  return map_.Index(Cell{static_cast<int>(std::floor(p.x)), static_cast<int>(std::floor(p.y))});
}

int Environment::Reset(Rng& rng) {
  const int cell = start_cells_[UniformIndex(rng, static_cast<uint32_t>(start_cells_.size()))];
  const Cell c = map_.CellAt(cell);
  position_.x = c.x + UniformUnit(rng);
  position_.y = c.y + UniformUnit(rng);
  return cell;
}

bool Environment::MoveIsBlockedReference(Position from, Position to) const {
  // The cells whose closed squares can touch the segment: those under its
  // bounding box, plus the neighbour below a coordinate that is exactly an
  // integer (the segment then lies on that neighbour's edge).
  const auto first_cell = [](double lo) {
    const double f = std::floor(lo);
    return static_cast<int>(f) - (f == lo ? 1 : 0);
  };
  const int x_lo = first_cell(std::min(from.x, to.x));
  const int x_hi = static_cast<int>(std::floor(std::max(from.x, to.x)));
  const int y_lo = first_cell(std::min(from.y, to.y));
  const int y_hi = static_cast<int>(std::floor(std::max(from.y, to.y)));
  for (int y = y_lo; y <= y_hi; ++y) {
    for (int x = x_lo; x <= x_hi; ++x) {
      if (map_.IsWall(x, y) && SegmentTouchesCell(from, to, Cell{x, y})) return true;
    }
  }
  return false;
}

StepResult Environment::Step(Action action, Rng& rng) {
  // Both coordinates' noise from one 64-bit draw, 32 bits each: far finer
  // than the noise needs, and one engine call fewer on the hottest path.
  const double n = dynamics_.noise;
  const uint64_t bits = rng();
  const double nx = -n + 2 * n * (static_cast<double>(bits >> 32) * 0x1.0p-32);
  const double ny = -n + 2 * n * (static_cast<double>(bits & 0xffffffffu) * 0x1.0p-32);
  // Create checked step_size <= 1 and noise < 0.5, so the move is shorter
  // than 1.5 per axis (plus rounding): within what MoveFast needs.
  return MoveFast(action, nx, ny);
}

StepResult Environment::StepWithNoise(Action action, double noise_x, double noise_y) {
  // Any noise is allowed here. MoveFast is right for moves shorter than 2
  // per axis; valid dynamics never make one of 1.5 or more, so anything
  // beyond that (or a NaN) takes the reference test, with room to spare for
  // the rounding of the end point.
  const double dx = kDx[action] * dynamics_.step_size + noise_x;
  const double dy = kDy[action] * dynamics_.step_size + noise_y;
  if (std::abs(dx) < 1.5 && std::abs(dy) < 1.5) [[likely]] {
    return MoveFast(action, noise_x, noise_y);
  }
  const Position to{position_.x + kDx[action] * dynamics_.step_size + noise_x,
                    position_.y + kDy[action] * dynamics_.step_size + noise_y};
  if (!MoveIsBlockedReference(position_, to)) position_ = to;
  StepResult result;
  result.state = StateOf(position_);
  result.terminal = goal_[result.state] != 0;
  result.reward = result.terminal ? 1.0 : 0.0;
  return result;
}

inline StepResult Environment::MoveFast(Action action, double noise_x, double noise_y) {
  const Position from = position_;
  const Position to{from.x + kDx[action] * dynamics_.step_size + noise_x,
                    from.y + kDy[action] * dynamics_.step_size + noise_y};
  const Floor from_x(from.x), from_y(from.y), to_x(to.x), to_y(to.y);
  const Cell from_cell{from_x.value, from_y.value};
  const Cell to_cell{to_x.value, to_y.value};
  const int from_state = map_.Index(from_cell);
  const uint32_t walls_near = walls_near_[from_state];
  // The same answer as MoveIsBlockedReference, bit for bit, with most of its
  // work skipped. A move of less than 2 per axis has its bounding box within
  // the 5 x 5 cells around `from_cell`, so `walls_near` holds every wall cell
  // the reference could try: when it is 0 (a cell in the middle of a room)
  // no move from here can be blocked.
  //
  // The commonest blocked move ends inside a wall cell. The reference always
  // tries that cell (it lies under the bounding box) and always finds it
  // touched, rounding included: with b in [X, X + 1), X + 1 - a.x >= b.x -
  // a.x and a.x - X >= a.x - b.x hold for the rounded differences too
  // (rounding is monotonic), so in SegmentTouchesCell every entering t is
  // <= 1 and every leaving t >= 1. No division needed.
  //
  // Otherwise it takes the reference's own test on the wall cells under the
  // bounding box, found with one mask instead of a loop over the box, and
  // called only when there are any (a wall cell beside the segment is
  // rare). The box's cell range on each axis is ceil(lo) - 1 .. floor(hi),
  // as in the reference (the neighbour below an integer lo touches the
  // segment too), and ceil(v) - 1 is floor(v) - (v is an integer).
  StepResult result;
  bool blocked = false;
  if (walls_near != 0) {
    const int to_bit =
        kSide * (to_cell.y - from_cell.y + kReach) + (to_cell.x - from_cell.x + kReach);
    if (((walls_near >> to_bit) & 1) != 0) {
      blocked = true;
    } else {
      const int x_lo =
          std::min(from_cell.x - from_x.exact, to_cell.x - to_x.exact) - from_cell.x + kReach;
      const int x_hi = std::max(from_cell.x, to_cell.x) - from_cell.x + kReach;
      const int y_lo =
          std::min(from_cell.y - from_y.exact, to_cell.y - to_y.exact) - from_cell.y + kReach;
      const int y_hi = std::max(from_cell.y, to_cell.y) - from_cell.y + kReach;
      const uint32_t candidates = walls_near & (kColumns[x_lo][x_hi] * kRows[y_lo][y_hi]);
      blocked = candidates != 0 && AnyWallTouched(from, to, from_cell, candidates);
    }
  }
  if (blocked) {
    result.state = from_state;
  } else {
    position_ = to;
    result.state = map_.Index(to_cell);
  }
  result.terminal = goal_[result.state] != 0;
  result.reward = result.terminal ? 1.0 : 0.0;
  return result;
}

bool Environment::AnyWallTouched(Position from, Position to, Cell from_cell, uint32_t candidates) {
  while (candidates != 0) {
    const int bit = std::countr_zero(candidates);
    const Cell c{from_cell.x + bit % kSide - kReach, from_cell.y + bit / kSide - kReach};
    if (SegmentTouchesCell(from, to, c)) return true;
    candidates &= candidates - 1;
  }
  return false;
}

}  // namespace policy_reuse
