// The dynamics of a grid domain with one task: where a trial starts, how an
// action moves the robot, and what it earns.
//
// As in the paper (section 5.1) the robot's position is continuous. Each of
// the four actions moves it `step_size` in its direction plus independent
// uniform noise in (-noise, noise) on each coordinate. An obstacle-avoidance
// system blocks any move whose straight segment touches a wall cell; the
// robot then stays put. The learner sees only the cell that holds the
// position. Entering a goal cell gives reward 1 and ends the trial.
#ifndef POLICY_REUSE_COMMON_ENVIRONMENT_H_
#define POLICY_REUSE_COMMON_ENVIRONMENT_H_

#include <cstdint>
#include <vector>

#include "absl/status/statusor.h"
#include "common/action.h"
#include "common/grid_map.h"
#include "common/random.h"
#include "common/task.h"

namespace policy_reuse {

struct Dynamics {
  double step_size = 1.0;
  double noise = 0.2;  // Half-width of the uniform noise per coordinate.
};

struct Position {
  double x = 0;
  double y = 0;
};

struct StepResult {
  int state = 0;
  double reward = 0;
  bool terminal = false;  // A goal was entered.
};

// True when the closed segment from `a` to `b` touches the closed unit square
// of cell `c`. Exposed for tests.
bool SegmentTouchesCell(Position a, Position b, Cell c);

class Environment {
 public:
  // Fails when `task` is not valid on `map` (see ValidateTask) or the
  // dynamics are out of range.
  static absl::StatusOr<Environment> Create(const GridMap& map, const Task& task,
                                            Dynamics dynamics = {});

  int num_states() const { return map_.num_cells(); }
  const GridMap& map() const { return map_; }
  const Dynamics& dynamics() const { return dynamics_; }
  bool IsGoal(int state) const { return goal_[state]; }

  // Starts a trial at a uniformly random point of a uniformly random free,
  // non-goal cell. Returns the state.
  int Reset(Rng& rng);

  // Applies `action` with noise and obstacle avoidance.
  StepResult Step(Action action, Rng& rng);

  // Applies `action` with the given noise draw, without randomness. Exposed
  // so tests can check the geometry exactly.
  StepResult StepWithNoise(Action action, double noise_x, double noise_y);

  // The obstacle test's definition, kept as the reference that the fast test
  // inside Step must match bit for bit: true when the closed segment from
  // `from` to `to` touches the closed square of a wall cell (or of a cell
  // outside the map). Tries SegmentTouchesCell on every wall cell under the
  // segment's bounding box. Exposed for tests.
  bool MoveIsBlockedReference(Position from, Position to) const;

  Position position() const { return position_; }
  int state() const { return StateOf(position_); }
  // Places the robot; `p` must lie in a free cell.
  void set_position(Position p) { position_ = p; }

 private:
  Environment(const GridMap& map, std::vector<uint8_t> goal, std::vector<int> start_cells,
              Dynamics dynamics);
  int StateOf(Position p) const;
  // Step's move with the given noise, for a move shorter than 2 on each
  // axis; the same outcome as the reference test, faster (see the .cc).
  StepResult MoveFast(Action action, double noise_x, double noise_y);
  // The rare part of MoveFast's obstacle test: whether the segment from
  // `from` (in `from_cell`) to `to` touches one of the `candidates`, wall
  // cells as bits of `from_cell`'s walls_near_ mask.
  static bool AnyWallTouched(Position from, Position to, Cell from_cell, uint32_t candidates);

  GridMap map_;
  std::vector<uint8_t> goal_;
  std::vector<int> start_cells_;
  // For each free cell, its 5 x 5 neighbourhood (the cell +-2 on each axis)
  // as a bit mask of wall cells, bit 5 * (dy + 2) + (dx + 2), cells outside
  // the map counting as walls: every cell a move of less than 2 on each
  // axis can touch (see MoveFast). All ones for wall cells: a robot
  // placed inside a wall (set_position forbids it) then never moves, as with
  // the reference, whose segment always touches that wall.
  std::vector<uint32_t> walls_near_;
  Dynamics dynamics_;
  Position position_;
};

}  // namespace policy_reuse

#endif  // POLICY_REUSE_COMMON_ENVIRONMENT_H_
