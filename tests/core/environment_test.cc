// Tasks and the office dynamics: validation, noise, obstacle avoidance,
// goals, starts.
#include "common/environment.h"

#include <algorithm>
#include <cmath>
#include <iomanip>
#include <string>
#include <utility>
#include <vector>

#include "common/office.h"
#include "common/office_2006.h"
#include "common/random.h"
#include "common/task.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/core/test_util.h"

namespace policy_reuse {
namespace {

using ::policy_reuse::testing::ChiSquare;
using ::policy_reuse::testing::ChiSquareCritical;
using ::policy_reuse::testing::Corridor;
using ::testing::HasSubstr;

Environment OfficeEnv(const Task& task = OfficeTaskOmega(), Dynamics dynamics = {}) {
  auto env = Environment::Create(OfficeMap(), task, dynamics);
  EXPECT_TRUE(env.ok()) << env.status();
  return *std::move(env);
}

void ExpectTaskInvalid(const GridMap& map, const Task& task, absl::string_view message_part) {
  const absl::Status s = ValidateTask(map, task);
  EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument) << s;
  EXPECT_THAT(std::string(s.message()), HasSubstr(std::string(message_part)));
  // Environment::Create applies the same checks.
  EXPECT_EQ(Environment::Create(map, task).status().code(), absl::StatusCode::kInvalidArgument);
}

// ---------------------------------------------------------------- tasks

TEST(TaskTest, OfficeTasksAreValid) {
  EXPECT_TRUE(ValidateTask(OfficeMap(), OfficeTaskOmega()).ok());
  for (const Task& t : OfficePastTasks()) EXPECT_TRUE(ValidateTask(OfficeMap(), t).ok()) << t.name;
  EXPECT_EQ(OfficeTaskOmega().goals, (std::vector<Cell>{{12, 15}}));
  EXPECT_EQ(OfficePastTask(1).goals, (std::vector<Cell>{{18, 14}}));
  EXPECT_EQ(OfficePastTask(2).goals, (std::vector<Cell>{{21, 1}}));
  EXPECT_EQ(OfficePastTask(3).goals, (std::vector<Cell>{{1, 1}}));
  EXPECT_EQ(OfficePastTask(4).goals, (std::vector<Cell>{{10, 18}}));
}

TEST(TaskTest, RejectsTaskWithoutGoal) {
  ExpectTaskInvalid(OfficeMap(), Task{"none", {}}, "no goal");
}

TEST(TaskTest, RejectsGoalInWall) {
  ExpectTaskInvalid(OfficeMap(), Task{"t", {{12, 15}, {8, 2}}}, "goal 1 at (8, 2) is a wall cell");
}

TEST(TaskTest, RejectsGoalOutsideMap) {
  ExpectTaskInvalid(OfficeMap(), Task{"t", {{24, 3}}}, "goal 0 at (24, 3) is outside the 24x21");
  ExpectTaskInvalid(OfficeMap(), Task{"t", {{-1, 3}}}, "outside");
  ExpectTaskInvalid(OfficeMap(), Task{"t", {{3, 21}}}, "outside");
}

TEST(TaskTest, RejectsDuplicateGoal) {
  ExpectTaskInvalid(OfficeMap(), Task{"t", {{1, 1}, {2, 2}, {1, 1}}},
                    "goal 2 at (1, 1) is listed twice");
}

TEST(TaskTest, RejectsAllFreeCellsGoals) {
  const GridMap map = Corridor(3);
  ExpectTaskInvalid(map, Task{"t", {{1, 1}, {2, 1}, {3, 1}}}, "every free cell is a goal");
  EXPECT_TRUE(ValidateTask(map, Task{"t", {{1, 1}, {3, 1}}}).ok());
}

TEST(EnvironmentTest, RejectsDynamicsOutOfRange) {
  for (const Dynamics d :
       {Dynamics{0.0, 0.2}, Dynamics{-1.0, 0.2}, Dynamics{1.5, 0.2}, Dynamics{NAN, 0.2},
        Dynamics{1.0, -0.1}, Dynamics{1.0, 0.5}, Dynamics{1.0, NAN}}) {
    auto env = Environment::Create(OfficeMap(), OfficeTaskOmega(), d);
    EXPECT_EQ(env.status().code(), absl::StatusCode::kInvalidArgument)
        << d.step_size << " " << d.noise;
  }
  EXPECT_TRUE(Environment::Create(OfficeMap(), OfficeTaskOmega(), Dynamics{1.0, 0.0}).ok());
}

TEST(EnvironmentTest, StatesAndGoals) {
  const Environment env = OfficeEnv();
  EXPECT_EQ(env.num_states(), 504);
  for (int s = 0; s < env.num_states(); ++s) {
    EXPECT_EQ(env.IsGoal(s), s == OfficeMap().Index(Cell{12, 15})) << s;
  }
}

// ---------------------------------------------------- SegmentTouchesCell

TEST(SegmentTouchesCellTest, InsideAndCrossing) {
  EXPECT_TRUE(SegmentTouchesCell({1.2, 1.2}, {1.8, 1.7}, Cell{1, 1}));  // Inside.
  EXPECT_TRUE(SegmentTouchesCell({0.5, 1.5}, {2.5, 1.5}, Cell{1, 1}));  // Straight through.
  EXPECT_TRUE(SegmentTouchesCell({0.5, 0.5}, {1.5, 1.5}, Cell{1, 1}));  // Ends inside.
  EXPECT_TRUE(SegmentTouchesCell({1.5, 1.5}, {1.5, 1.5}, Cell{1, 1}));  // A point inside.
  EXPECT_FALSE(SegmentTouchesCell({0.5, 0.5}, {0.5, 0.5}, Cell{1, 1}));
  EXPECT_FALSE(SegmentTouchesCell({0.5, 0.5}, {0.9, 0.6}, Cell{1, 1}));    // Stops short.
  EXPECT_FALSE(SegmentTouchesCell({3.5, 0.5}, {3.5, 5.5}, Cell{1, 1}));    // Parallel, beside.
  EXPECT_FALSE(SegmentTouchesCell({0.5, 2.5}, {5.5, 2.5}, Cell{1, 1}));    // Parallel, below.
  EXPECT_FALSE(SegmentTouchesCell({0.5, 0.5}, {-3.5, -0.5}, Cell{1, 1}));  // Pointing away.
}

TEST(SegmentTouchesCellTest, EdgesCount) {
  // Ending exactly on an edge.
  EXPECT_TRUE(SegmentTouchesCell({0.5, 1.5}, {1.0, 1.5}, Cell{1, 1}));
  EXPECT_TRUE(SegmentTouchesCell({1.5, 3.0}, {1.5, 2.0}, Cell{1, 1}));
  // Starting exactly on an edge and moving away.
  EXPECT_TRUE(SegmentTouchesCell({2.0, 1.5}, {3.0, 1.5}, Cell{1, 1}));
  // Running along an edge.
  EXPECT_TRUE(SegmentTouchesCell({0.0, 1.0}, {3.0, 1.0}, Cell{1, 1}));
  EXPECT_TRUE(SegmentTouchesCell({2.0, 0.0}, {2.0, 3.0}, Cell{1, 1}));
  // Just beyond the edge.
  EXPECT_FALSE(SegmentTouchesCell({0.0, 0.999}, {3.0, 0.999}, Cell{1, 1}));
  EXPECT_FALSE(SegmentTouchesCell({0.5, 1.5}, {0.999, 1.5}, Cell{1, 1}));
}

TEST(SegmentTouchesCellTest, CornersCount) {
  // The anti-diagonal x + y = 2 passes exactly through the corner (1, 1),
  // which is a corner of cells (0, 0), (1, 0), (0, 1) and (1, 1).
  for (const Cell c : {Cell{0, 0}, Cell{1, 0}, Cell{0, 1}, Cell{1, 1}}) {
    EXPECT_TRUE(SegmentTouchesCell({0.0, 2.0}, {2.0, 0.0}, c)) << c.x << "," << c.y;
    EXPECT_TRUE(SegmentTouchesCell({2.0, 0.0}, {0.0, 2.0}, c)) << c.x << "," << c.y;
  }
  // Only touching the corner of (0, 0): x + y = 2 with x in [0.5, 1.5]
  // meets (0, 0) at (1, 1) only, and does not reach (1, 0)'s interior.
  EXPECT_TRUE(SegmentTouchesCell({0.5, 1.5}, {1.0, 1.0}, Cell{0, 0}));
  EXPECT_TRUE(SegmentTouchesCell({1.0, 1.0}, {1.5, 0.5}, Cell{0, 0}));
  // The neighbouring diagonal x + y = 2.0625 misses (0, 0) by a hair.
  EXPECT_FALSE(SegmentTouchesCell({0.0, 2.0625}, {2.0625, 0.0}, Cell{0, 0}));
  EXPECT_TRUE(SegmentTouchesCell({0.0, 2.0625}, {2.0625, 0.0}, Cell{1, 1}));
  // Ending on a corner.
  EXPECT_TRUE(SegmentTouchesCell({0.5, 0.5}, {1.0, 1.0}, Cell{1, 1}));
  EXPECT_TRUE(SegmentTouchesCell({2.5, 0.5}, {2.0, 1.0}, Cell{1, 1}));
  EXPECT_FALSE(SegmentTouchesCell({2.5, 0.5}, {2.0625, 0.9375}, Cell{1, 1}));
}

// An independent test for generic (non-degenerate) segments: a segment meets
// a closed box when their bounding boxes overlap and the box's corners are
// not all strictly on one side of the segment's line.
bool ReferenceTouches(Position a, Position b, Cell c) {
  if (std::max(a.x, b.x) < c.x || std::min(a.x, b.x) > c.x + 1 || std::max(a.y, b.y) < c.y ||
      std::min(a.y, b.y) > c.y + 1) {
    return false;
  }
  int positive = 0, negative = 0;
  for (const double cx : {0.0, 1.0}) {
    for (const double cy : {0.0, 1.0}) {
      const double cross = (b.x - a.x) * (c.y + cy - a.y) - (b.y - a.y) * (c.x + cx - a.x);
      positive += cross > 0;
      negative += cross < 0;
    }
  }
  return positive < 4 && negative < 4;
}

TEST(SegmentTouchesCellTest, AgreesWithSeparatingAxisReferenceOnRandomSegments) {
  Rng rng = MakeRng(7, 0);
  int touching = 0;
  for (int i = 0; i < 200000; ++i) {
    const Position a{UniformIn(rng, 0, 4), UniformIn(rng, 0, 4)};
    const Position b{a.x + UniformIn(rng, -1.5, 1.5), a.y + UniformIn(rng, -1.5, 1.5)};
    const Cell c{static_cast<int>(UniformIndex(rng, 4)), static_cast<int>(UniformIndex(rng, 4))};
    const bool expected = ReferenceTouches(a, b, c);
    ASSERT_EQ(SegmentTouchesCell(a, b, c), expected)
        << "(" << a.x << "," << a.y << ")-(" << b.x << "," << b.y << ") cell " << c.x << "," << c.y;
    ASSERT_EQ(SegmentTouchesCell(b, a, c), expected);
    touching += expected;
  }
  // Both outcomes are well represented.
  EXPECT_GT(touching, 20000);
  EXPECT_LT(touching, 180000);
}

// -------------------------------------------------------------- dynamics

constexpr double kEps = 1e-12;

TEST(DynamicsTest, NoiseStaysWithinBoundsAndSpansThem) {
  Environment env = OfficeEnv();
  Rng rng = MakeRng(11, 0);
  env.Reset(rng);
  double min_noise = 1, max_noise = -1;
  int moved = 0, blocked = 0;
  constexpr double kStep = 1.0, kNoise = 0.2;
  const double dx[] = {0, 1, 0, -1}, dy[] = {-1, 0, 1, 0};
  for (int i = 0; i < 100000; ++i) {
    const auto action = static_cast<Action>(UniformIndex(rng, kNumActions));
    const Position before = env.position();
    const StepResult r = env.Step(action, rng);
    const Position after = env.position();
    if (after.x == before.x && after.y == before.y) {
      ++blocked;
    } else {
      ++moved;
      const double nx = after.x - before.x - dx[action] * kStep;
      const double ny = after.y - before.y - dy[action] * kStep;
      ASSERT_LE(std::abs(nx), kNoise + kEps) << i;
      ASSERT_LE(std::abs(ny), kNoise + kEps) << i;
      min_noise = std::min({min_noise, nx, ny});
      max_noise = std::max({max_noise, nx, ny});
    }
    if (r.terminal) env.Reset(rng);
  }
  EXPECT_GT(moved, 30000);
  EXPECT_GT(blocked, 5000);
  // The extremes of (-0.2, 0.2) are approached. (The mean of the noise of
  // moves that were not blocked is not 0: blocking depends on the noise.)
  EXPECT_LT(min_noise, -0.199);
  EXPECT_GT(max_noise, 0.199);
}

TEST(DynamicsTest, NoiseIsUniform) {
  // In an open room, far from walls, no move is blocked; the noise on each
  // coordinate falls evenly into 8 bins of (-0.2, 0.2).
  Environment env = OfficeEnv();
  Rng rng = MakeRng(12, 0);
  std::vector<long> bins(8, 0);
  for (int i = 0; i < 40000; ++i) {
    env.set_position({4.5, 4.5});  // Upper-left room, cells 1..7 x 1..7.
    const auto action = static_cast<Action>(i % kNumActions);
    env.Step(action, rng);
    const Position p = env.position();
    const double dx[] = {0, 1, 0, -1}, dy[] = {-1, 0, 1, 0};
    const double nx = p.x - 4.5 - dx[action], ny = p.y - 4.5 - dy[action];
    bins[std::clamp(static_cast<int>((nx + 0.2) / 0.05), 0, 7)]++;
    bins[std::clamp(static_cast<int>((ny + 0.2) / 0.05), 0, 7)]++;
  }
  EXPECT_LT(ChiSquare(bins, std::vector<double>(8, 1.0 / 8)), ChiSquareCritical(7));
}

TEST(DynamicsTest, FreeMoveWithExactNoise) {
  Environment env = OfficeEnv();
  env.set_position({4.5, 4.5});
  StepResult r = env.StepWithNoise(kEast, 0.125, -0.0625);
  EXPECT_EQ(env.position().x, 5.625);
  EXPECT_EQ(env.position().y, 4.4375);
  EXPECT_EQ(r.state, OfficeMap().Index(Cell{5, 4}));
  EXPECT_EQ(r.reward, 0.0);
  EXPECT_FALSE(r.terminal);
  r = env.StepWithNoise(kNorth, 0, 0);
  EXPECT_EQ(env.position().y, 3.4375);
  EXPECT_EQ(r.state, OfficeMap().Index(Cell{5, 3}));
  r = env.StepWithNoise(kWest, 0, 0);
  EXPECT_EQ(env.position().x, 4.625);
  r = env.StepWithNoise(kSouth, 0, 0);
  EXPECT_EQ(env.position().y, 4.4375);
  EXPECT_EQ(r.state, OfficeMap().Index(Cell{4, 4}));
  EXPECT_EQ(env.state(), r.state);
}

// Expects the move to leave the robot exactly where it was.
void ExpectBlocked(Environment& env, Position from, Action a, double nx, double ny) {
  env.set_position(from);
  const StepResult r = env.StepWithNoise(a, nx, ny);
  EXPECT_EQ(env.position().x, from.x) << from.x << "," << from.y << " action " << a;
  EXPECT_EQ(env.position().y, from.y) << from.x << "," << from.y << " action " << a;
  EXPECT_EQ(r.state, env.map().Index(Cell{static_cast<int>(std::floor(from.x)),
                                          static_cast<int>(std::floor(from.y))}));
  EXPECT_EQ(r.reward, 0.0);
}

void ExpectMoved(Environment& env, Position from, Action a, double nx, double ny) {
  const double dx[] = {0, 1, 0, -1}, dy[] = {-1, 0, 1, 0};
  env.set_position(from);
  env.StepWithNoise(a, nx, ny);
  EXPECT_EQ(env.position().x, from.x + dx[a] + nx) << from.x << "," << from.y << " action " << a;
  EXPECT_EQ(env.position().y, from.y + dy[a] + ny) << from.x << "," << from.y << " action " << a;
}

TEST(DynamicsTest, MoveIntoAdjacentWallIsBlocked) {
  Environment env = OfficeEnv();
  // Cell (1, 1) has walls to the north and west.
  ExpectBlocked(env, {1.5, 1.5}, kWest, 0, 0);
  ExpectBlocked(env, {1.5, 1.5}, kNorth, 0, 0);
  ExpectBlocked(env, {1.5, 1.5}, kWest, 0.2, 0.1);
  ExpectBlocked(env, {1.5, 1.5}, kNorth, -0.2, 0.2);
  // Cell (22, 19) has walls to the south and east.
  ExpectBlocked(env, {22.5, 19.5}, kEast, -0.2, 0);
  ExpectBlocked(env, {22.5, 19.5}, kSouth, 0, -0.2);
  // Room walls: (7, 2) is west of the wall cell (8, 2).
  ExpectBlocked(env, {7.5, 2.5}, kEast, 0, 0);
  // The same robot can still move away from the wall.
  ExpectMoved(env, {1.5, 1.5}, kEast, 0, 0);
  ExpectMoved(env, {1.5, 1.5}, kSouth, 0.1, -0.1);
}

TEST(DynamicsTest, MoveEndingNearWallDependsOnContact) {
  Environment env = OfficeEnv();
  // From x = 2.3 a move West by 1.2 would end at 1.1: clear of the wall
  // column x in [0, 1], so it is allowed...
  ExpectMoved(env, {2.5, 1.5}, kWest, 0.2, 0);
  ExpectMoved(env, {2.3, 1.5}, kWest, -0.2, 0);
  // ...but ending at or beyond x = 1 touches the wall cell and is blocked.
  ExpectBlocked(env, {2.0, 1.5}, kWest, 0, 0);
  ExpectBlocked(env, {1.9, 1.5}, kWest, 0.05, 0);
  // Sliding along: a move East in cell (1, 1) whose noise takes y below 1
  // touches the wall row y in [0, 1].
  ExpectBlocked(env, {1.5, 1.05}, kEast, 0, -0.1);
  ExpectMoved(env, {1.5, 1.15}, kEast, 0, -0.1);
}

TEST(DynamicsTest, MoveCrossingOneCellWallIsBlocked) {
  Environment env = OfficeEnv();
  // Wall cell (8, 2) separates free cells (7, 2) and (9, 2). A move East of
  // 1.2 from x = 7.9 would land at 9.1, in a free cell, through the wall.
  ASSERT_TRUE(OfficeMap().IsWall(8, 2));
  ASSERT_FALSE(OfficeMap().IsWall(7, 2));
  ASSERT_FALSE(OfficeMap().IsWall(9, 2));
  ExpectBlocked(env, {7.9, 2.5}, kEast, 0.2, 0);
  ExpectBlocked(env, {9.1, 2.5}, kWest, -0.2, 0);
  // Wall row 8 between the upper-left room and the corridor, at x = 5.
  ASSERT_TRUE(OfficeMap().IsWall(5, 8));
  ExpectBlocked(env, {5.5, 7.9}, kSouth, 0, 0.2);
  ExpectBlocked(env, {5.5, 9.1}, kNorth, 0, -0.2);
  // The door at (3, 8) lets the same move through when it stays inside the
  // door's column...
  ExpectMoved(env, {3.5, 7.9}, kSouth, 0, 0.2);
  ExpectMoved(env, {3.5, 9.1}, kNorth, 0.1, -0.2);
  // ...and blocks it when the segment clips the door frame, even though it
  // ends in a free corridor cell.
  ASSERT_FALSE(OfficeMap().IsWall(2, 9));
  ASSERT_FALSE(OfficeMap().IsWall(4, 9));
  ExpectBlocked(env, {3.05, 7.9}, kSouth, -0.1, 0.2);  // Ends at (2.95, 9.1).
  ExpectBlocked(env, {3.95, 7.9}, kSouth, 0.1, 0.2);   // Ends at (4.05, 9.1).
}

TEST(DynamicsTest, MoveTouchingWallCornerIsBlocked) {
  // A 5x5 map whose only interior wall is (2, 2).
  const GridMap map = testing::ParseOrDie(
      "#####\n"
      "#...#\n"
      "#.#.#\n"
      "#...#\n"
      "#####\n");
  auto env = Environment::Create(map, Task{"t", {{3, 3}}});
  ASSERT_TRUE(env.ok());
  // East by 1 with noise (0.125, 0.25) from (1.875, 1.75): the segment to
  // (3, 2) stays above the wall (y < 2) except at its end, the wall's
  // top-right corner, so it touches the wall and is blocked.
  ExpectBlocked(*env, {1.875, 1.75}, kEast, 0.125, 0.25);
  // Ending just short of the wall's top edge: clear.
  ExpectMoved(*env, {1.875, 1.75}, kEast, 0.125, 0.1875);
}

TEST(DynamicsTest, NeverInsideWallOnLongRandomWalk) {
  Environment env = OfficeEnv();
  Rng rng = MakeRng(13, 0);
  env.Reset(rng);
  std::vector<int> visits(env.num_states(), 0);
  for (int i = 0; i < 200000; ++i) {
    const StepResult r = env.Step(static_cast<Action>(UniformIndex(rng, kNumActions)), rng);
    const Position p = env.position();
    const Cell c{static_cast<int>(std::floor(p.x)), static_cast<int>(std::floor(p.y))};
    ASSERT_FALSE(OfficeMap().IsWall(c)) << "step " << i << " at " << p.x << "," << p.y;
    ASSERT_EQ(r.state, OfficeMap().Index(c));
    ++visits[r.state];
    if (r.terminal) env.Reset(rng);
  }
  // The walk gets everywhere: every free cell is visited.
  for (const int s : OfficeMap().free_cells()) EXPECT_GT(visits[s], 0) << s;
}

TEST(DynamicsTest, EnteringGoalGivesRewardOneAndEndsTrial) {
  Environment env = OfficeEnv();
  const int goal = OfficeMap().Index(Cell{12, 15});
  env.set_position({11.5, 15.5});
  StepResult r = env.StepWithNoise(kEast, 0.1, -0.1);
  EXPECT_EQ(r.state, goal);
  EXPECT_EQ(r.reward, 1.0);
  EXPECT_TRUE(r.terminal);
  EXPECT_TRUE(env.IsGoal(r.state));
  // From every side.
  Rng rng = MakeRng(1, 2);
  for (const auto& [from, action] : std::vector<std::pair<Position, Action>>{
           {{12.5, 14.5}, kSouth}, {{13.5, 15.5}, kWest}, {{12.5, 16.5}, kNorth}}) {
    env.set_position(from);
    r = env.Step(action, rng);
    EXPECT_EQ(r.state, goal);
    EXPECT_EQ(r.reward, 1.0);
    EXPECT_TRUE(r.terminal);
  }
  // A step elsewhere earns nothing.
  env.set_position({10.5, 15.5});
  r = env.StepWithNoise(kEast, 0, 0);
  EXPECT_EQ(r.reward, 0.0);
  EXPECT_FALSE(r.terminal);
}

TEST(DynamicsTest, ResetNeverStartsInGoalOrWallAndIsUniform) {
  Environment env = OfficeEnv();
  Rng rng = MakeRng(14, 0);
  std::vector<long> counts(env.num_states(), 0);
  constexpr int kResets = 352 * 300;
  double frac_x = 0, frac_y = 0;
  for (int i = 0; i < kResets; ++i) {
    const int s = env.Reset(rng);
    ASSERT_EQ(s, env.state());
    ASSERT_FALSE(env.IsGoal(s));
    ASSERT_FALSE(OfficeMap().IsWall(OfficeMap().CellAt(s)));
    ++counts[s];
    const Cell c = OfficeMap().CellAt(s);
    frac_x += env.position().x - c.x;
    frac_y += env.position().y - c.y;
  }
  // Uniform over the 352 free non-goal cells.
  std::vector<double> p(env.num_states(), 0.0);
  for (const int s : OfficeMap().free_cells()) {
    if (!env.IsGoal(s)) p[s] = 1.0 / 352;
  }
  EXPECT_LT(ChiSquare(counts, p), ChiSquareCritical(351));
  // Uniform within the cell.
  EXPECT_NEAR(frac_x / kResets, 0.5, 0.005);
  EXPECT_NEAR(frac_y / kResets, 0.5, 0.005);
}

TEST(DynamicsTest, ResetWithManyGoalsUsesRemainingCells) {
  const GridMap map = Corridor(4);
  auto env = Environment::Create(map, Task{"t", {{1, 1}, {2, 1}, {4, 1}}});
  ASSERT_TRUE(env.ok());
  Rng rng = MakeRng(15, 0);
  for (int i = 0; i < 100; ++i) EXPECT_EQ(env->Reset(rng), map.Index(Cell{3, 1}));
}

// ------------------------------------------------- the fast obstacle test
//
// Step runs a faster obstacle test than MoveIsBlockedReference (a per-cell
// mask of nearby walls and a shortcut for moves ending inside a wall). It
// must decide every move exactly as the reference does, boundary cases
// included, or the learning results would change.

// A w x h map with a wall border and each inner cell a wall with probability
// `walls`; at least two free cells.
GridMap RandomMap(Rng& rng, int w, int h, double walls) {
  std::string text;
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      const bool border = x == 0 || y == 0 || x == w - 1 || y == h - 1;
      const bool forced_free = y == 1 && (x == 1 || x == 2);
      text += border || (!forced_free && Bernoulli(rng, walls)) ? '#' : '.';
    }
    text += '\n';
  }
  return ::policy_reuse::testing::ParseOrDie(text);
}

struct ObstacleCounts {
  long moves = 0;
  long blocked = 0;
  long on_boundary = 0;  // Moves ending on a cell edge (an integer coordinate).
};

// Moves the robot from `from` with the given noise through StepWithNoise
// and expects exactly the reference's outcome, bit for bit.
void ExpectStepMatchesReference(Environment& env, Position from, Action a, double nx, double ny,
                                ObstacleCounts& counts) {
  const double dx[] = {0, 1, 0, -1}, dy[] = {-1, 0, 1, 0};
  const double step = env.dynamics().step_size;
  // The same expression as Environment::StepWithNoise, so the same rounding.
  const Position to{from.x + dx[a] * step + nx, from.y + dy[a] * step + ny};
  const bool blocked = env.MoveIsBlockedReference(from, to);
  const Position expected = blocked ? from : to;
  env.set_position(from);
  const StepResult r = env.StepWithNoise(a, nx, ny);
  ASSERT_EQ(env.position().x, expected.x)
      << std::setprecision(17) << "from (" << from.x << ", " << from.y << ") action " << a
      << " noise " << nx << ", " << ny
      << (blocked ? ": the reference blocks it" : ": the reference allows it");
  ASSERT_EQ(env.position().y, expected.y)
      << std::setprecision(17) << "from (" << from.x << ", " << from.y << ") action " << a
      << " noise " << nx << ", " << ny;
  ASSERT_EQ(r.state, env.map().Index(Cell{static_cast<int>(std::floor(expected.x)),
                                          static_cast<int>(std::floor(expected.y))}));
  ++counts.moves;
  counts.blocked += blocked;
  counts.on_boundary += to.x == std::floor(to.x) || to.y == std::floor(to.y);
}

Environment EnvOn(const GridMap& map, Dynamics dynamics) {
  const Task task{"any", {map.CellAt(map.free_cells().front())}};
  auto env = Environment::Create(map, task, dynamics);
  EXPECT_TRUE(env.ok()) << env.status();
  return *std::move(env);
}

// Every free cell, start points on a grid that includes the cell's edges
// and its last double before the next cell, every action, and noise on a
// grid that includes 0, the office's +-0.2 and values that make a move of
// exactly 1.5 minus a little.
void ExpectGridMatchesReference(const GridMap& map, Dynamics dynamics, ObstacleCounts& counts) {
  Environment env = EnvOn(map, dynamics);
  // The last coordinate is the cell's last double (c + 1 - ulp), computed
  // from c + 1: c + 0.99999999999999989 would round to c + 1.
  const std::vector<double> offsets = {0.0, 0.2, 0.5, 0.8, 1.0};
  const std::vector<double> noise = {-0.49, -0.45, -0.2, -0.1, 0.0, 0.1, 0.2, 0.45, 0.49};
  const auto coordinate = [](int c, double u) {
    return u == 1.0 ? std::nextafter(c + 1.0, 0.0) : c + u;
  };
  for (const int cell : map.free_cells()) {
    const Cell c = map.CellAt(cell);
    for (const double u : offsets) {
      for (const double v : offsets) {
        const Position from{coordinate(c.x, u), coordinate(c.y, v)};
        for (int a = 0; a < kNumActions; ++a) {
          for (const double nx : noise) {
            for (const double ny : noise) {
              ExpectStepMatchesReference(env, from, static_cast<Action>(a), nx, ny, counts);
              if (::testing::Test::HasFatalFailure()) return;
            }
          }
        }
      }
    }
  }
}

// Random starts and noise, a quarter of them aimed at a cell edge: the
// noise is chosen to end the move on an integer coordinate.
void ExpectRandomMovesMatchReference(const GridMap& map, Dynamics dynamics, Rng& rng, int moves,
                                     ObstacleCounts& counts) {
  Environment env = EnvOn(map, dynamics);
  const double dx[] = {0, 1, 0, -1}, dy[] = {-1, 0, 1, 0};
  const std::vector<int>& free = map.free_cells();
  for (int i = 0; i < moves; ++i) {
    const Cell c = map.CellAt(free[UniformIndex(rng, static_cast<uint32_t>(free.size()))]);
    const Position from{c.x + UniformUnit(rng), c.y + UniformUnit(rng)};
    const auto a = static_cast<Action>(UniformIndex(rng, kNumActions));
    const double n = dynamics.noise;
    double nx = UniformIn(rng, -n, n);
    double ny = UniformIn(rng, -n, n);
    if (Bernoulli(rng, 0.25)) {
      const double x = from.x + dx[a] * dynamics.step_size;
      const double target = std::round(x + nx);
      if (std::abs(target - x) < n) nx = target - x;
    }
    if (Bernoulli(rng, 0.25)) {
      const double y = from.y + dy[a] * dynamics.step_size;
      const double target = std::round(y + ny);
      if (std::abs(target - y) < n) ny = target - y;
    }
    ExpectStepMatchesReference(env, from, a, nx, ny, counts);
    if (::testing::Test::HasFatalFailure()) return;
  }
}

TEST(FastObstacleTest, MatchesReferenceOnAGridOverTheOfficeMaps) {
  for (const Dynamics dynamics : {Dynamics{}, Dynamics{0.5, 0.49}, Dynamics{1.0, 0.49}}) {
    ObstacleCounts counts;
    ExpectGridMatchesReference(OfficeMap(), dynamics, counts);
    ASSERT_FALSE(HasFatalFailure());
    ExpectGridMatchesReference(Office2006Map(), dynamics, counts);
    ASSERT_FALSE(HasFatalFailure());
    // Both outcomes and the edge cases are well represented.
    EXPECT_GT(counts.blocked, counts.moves / 10);
    EXPECT_LT(counts.blocked, counts.moves * 9 / 10);
    EXPECT_GT(counts.on_boundary, counts.moves / 20);
  }
}

TEST(FastObstacleTest, MatchesReferenceOnRandomMovesAndMaps) {
  Rng rng = MakeRng(16, 0);
  ObstacleCounts counts;
  for (const Dynamics dynamics : {Dynamics{}, Dynamics{0.3, 0.45}}) {
    ExpectRandomMovesMatchReference(OfficeMap(), dynamics, rng, 200000, counts);
    ASSERT_FALSE(HasFatalFailure());
    ExpectRandomMovesMatchReference(Office2006Map(), dynamics, rng, 200000, counts);
    ASSERT_FALSE(HasFatalFailure());
  }
  for (int m = 0; m < 40; ++m) {
    const int w = 3 + static_cast<int>(UniformIndex(rng, 30));
    const int h = 3 + static_cast<int>(UniformIndex(rng, 30));
    const GridMap map = RandomMap(rng, w, h, UniformIn(rng, 0.0, 0.6));
    const Dynamics dynamics{UniformIn(rng, 0.05, 1.0), UniformIn(rng, 0.0, 0.49)};
    ExpectRandomMovesMatchReference(map, dynamics, rng, 20000, counts);
    ASSERT_FALSE(HasFatalFailure()) << "map\n" << map.ToText();
  }
  EXPECT_GT(counts.blocked, counts.moves / 10);
  EXPECT_LT(counts.blocked, counts.moves * 9 / 10);
  EXPECT_GT(counts.on_boundary, counts.moves / 20);
}

TEST(FastObstacleTest, ARobotInsideAWallNeverMovesAsWithTheReference) {
  // set_position forbids it, but a robot inside a wall gets the reference's
  // answer too: its segment always touches that wall.
  Rng rng = MakeRng(17, 0);
  Environment env = OfficeEnv();
  ObstacleCounts counts;
  for (int i = 0; i < 2000; ++i) {
    const Cell c{static_cast<int>(UniformIndex(rng, 24)), static_cast<int>(UniformIndex(rng, 21))};
    if (!env.map().IsWall(c)) continue;
    const Position from{c.x + UniformUnit(rng), c.y + UniformUnit(rng)};
    ExpectStepMatchesReference(env, from, static_cast<Action>(UniformIndex(rng, kNumActions)),
                               UniformIn(rng, -0.2, 0.2), UniformIn(rng, -0.2, 0.2), counts);
    ASSERT_FALSE(HasFatalFailure());
  }
  EXPECT_GT(counts.moves, 100);
  EXPECT_EQ(counts.blocked, counts.moves);
}

TEST(FastObstacleTest, LongMovesTakeTheReferencePath) {
  // Only StepWithNoise can ask for a move of 1.5 or more; such a move may
  // reach past the 5 x 5 cells the fast test knows, so it takes the
  // reference test. From (4.5, 2.5) in the upper-left room (free cells
  // x = 1..7, wall column x = 8 in row 2): 1 + 0.9 east stays in the room,
  // 1 + 2.5 east ends on the wall's edge; 1 + 1.4 south stays free, 1 + 3.2
  // north leaves the map.
  Environment env = OfficeEnv();
  ObstacleCounts counts;
  ExpectStepMatchesReference(env, {4.5, 2.5}, kEast, 0.9, 0.0, counts);
  EXPECT_EQ(counts.blocked, 0);
  ExpectStepMatchesReference(env, {4.5, 2.5}, kEast, 2.5, 0.0, counts);
  EXPECT_EQ(counts.blocked, 1);
  ExpectStepMatchesReference(env, {4.5, 2.5}, kSouth, 0.0, 1.4, counts);
  EXPECT_EQ(counts.blocked, 1);
  ExpectStepMatchesReference(env, {4.5, 2.5}, kNorth, 0.0, -3.2, counts);
  EXPECT_EQ(counts.blocked, 2);
}

}  // namespace
}  // namespace policy_reuse
