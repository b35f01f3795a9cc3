#include "common/environment.h"

#include <algorithm>
#include <cmath>
#include <utility>

#include "absl/strings/str_cat.h"

namespace policy_reuse {
namespace {

constexpr double kDx[kNumActions] = {0, 1, 0, -1};
constexpr double kDy[kNumActions] = {-1, 0, 1, 0};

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
    : map_(map), goal_(std::move(goal)), start_cells_(std::move(start_cells)), dynamics_(dynamics) {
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

bool Environment::MoveIsBlocked(Position from, Position to) const {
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
  return StepWithNoise(action, nx, ny);
}

StepResult Environment::StepWithNoise(Action action, double noise_x, double noise_y) {
  const Position to{position_.x + kDx[action] * dynamics_.step_size + noise_x,
                    position_.y + kDy[action] * dynamics_.step_size + noise_y};
  if (!MoveIsBlocked(position_, to)) position_ = to;
  StepResult result;
  result.state = StateOf(position_);
  result.terminal = goal_[result.state] != 0;
  result.reward = result.terminal ? 1.0 : 0.0;
  return result;
}

}  // namespace policy_reuse
