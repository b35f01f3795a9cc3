// The prior over a library (library_prior.h): goal distances, the ranking
// rules, and a library of 10,000 policies searched with the default
// request.
#include "common/library_prior.h"

#include <map>
#include <memory>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "common/converged_policy.h"
#include "common/office.h"
#include "common/parallel.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/core/office_library.h"
#include "tests/core/test_util.h"

namespace policy_reuse {
namespace {

using ::testing::HasSubstr;

LibraryEntry Entry(std::string id, std::vector<Cell> goals, int num_states = 504) {
  LibraryEntry e;
  e.id = std::move(id);
  e.goals = std::move(goals);
  e.num_states = num_states;
  return e;
}

TEST(LibraryPriorTest, GoalDistancesAreShortestPathsAroundWalls) {
  const GridMap corridor = testing::Corridor(6);
  const std::vector<int> d = GoalDistances(corridor, Task{"t", {Cell{2, 1}}});
  EXPECT_EQ(d[corridor.Index({1, 1})], 1);
  EXPECT_EQ(d[corridor.Index({2, 1})], 0);
  EXPECT_EQ(d[corridor.Index({6, 1})], 4);
  EXPECT_EQ(d[corridor.Index({0, 0})], -1);  // A wall.
  // On the office map, (12, 15) to (10, 18) is 5 steps; to (1, 1) through
  // the doors it is far more than the straight-line 18.
  const std::vector<int> office = GoalDistances(OfficeMap(), OfficeTaskOmega());
  EXPECT_EQ(office[OfficeMap().Index({10, 18})], 5);
  EXPECT_GT(office[OfficeMap().Index({1, 1})], 25);
}

TEST(LibraryPriorTest, RanksByLabelsThenStoredSimilarityThenDistance) {
  std::vector<LibraryEntry> library = {
      Entry("far", {{1, 1}}),         Entry("near", {{11, 15}}),
      Entry("mid", {{18, 14}}),       Entry("other-domain", {{12, 15}}, 99),
      Entry("unknown", {}),           Entry("labelled-far", {{21, 1}}),
      Entry("measured-far", {{1, 2}})};
  library[5].labels = {"team=nav", "x"};
  library[6].stored_similarity = 0.2;
  PriorConfig config;
  auto r = RankLibrary(OfficeMap(), OfficeTaskOmega(), library, config, 3);
  ASSERT_TRUE(r.ok()) << r.status();
  ASSERT_EQ(r->considered.size(), 3u);
  EXPECT_EQ(r->considered[0].entry, 6);  // A measurement outranks an estimate.
  EXPECT_EQ(r->considered[1].entry, 1);
  EXPECT_EQ(r->considered[2].entry, 2);
  EXPECT_EQ(r->other_domain, 1);
  EXPECT_EQ(r->not_considered, 3);
  EXPECT_TRUE(r->ranked);
  EXPECT_THAT(r->considered[1].reason, HasSubstr("rank 2 of 6"));
  EXPECT_THAT(r->considered[1].reason, HasSubstr("1.0 cells"));
  EXPECT_THAT(r->summary, HasSubstr("top 3 of 6"));

  config.labels = {"team=nav"};
  r = RankLibrary(OfficeMap(), OfficeTaskOmega(), library, config, 2);
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r->considered[0].entry, 5);
  EXPECT_EQ(r->considered[0].labels_matched, 1);
  EXPECT_THAT(r->considered[0].reason, HasSubstr("1 of the 1 labels named"));

  config = PriorConfig{};
  config.use_stored_similarity = false;
  r = RankLibrary(OfficeMap(), OfficeTaskOmega(), library, config, 1);
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r->considered[0].entry, 1);
}

TEST(LibraryPriorTest, ASmallLibraryIsTakenWholeInItsOrder) {
  const std::vector<LibraryEntry> library = {Entry("a", {{1, 1}}), Entry("b", {{12, 14}})};
  auto r = RankLibrary(OfficeMap(), OfficeTaskOmega(), library, PriorConfig{}, 4);
  ASSERT_TRUE(r.ok());
  ASSERT_EQ(r->considered.size(), 2u);
  EXPECT_EQ(r->considered[0].entry, 0);
  EXPECT_FALSE(r->ranked);
  EXPECT_FALSE(RankLibrary(OfficeMap(), OfficeTaskOmega(), library, PriorConfig{}, 0).ok());
  EXPECT_FALSE(RankLibrary(OfficeMap(), Task{"bad", {{0, 0}}}, library, PriorConfig{}, 2).ok());
}

TEST(LibraryPriorTest, CandidateCountFollowsTheBudget) {
  MethodConfig c;
  EXPECT_EQ(PriorCandidateCount(c, PriorConfig{}), 4);  // 100 / 25.
  c.selection_trials = 400;
  EXPECT_EQ(PriorCandidateCount(c, PriorConfig{}), 16);
  c.kind = MethodKind::kBandit;
  c.selection_trials = 20;
  // 20 / 25 = 0 -> 1.
  EXPECT_EQ(PriorCandidateCount(c, PriorConfig{}), 1);
  PriorConfig p;
  p.min_trials_per_candidate = 2;
  // 10 would need 10 * 4 = 40 > 20 trials; 6 needs 18.
  EXPECT_EQ(PriorCandidateCount(c, p), 6);
  p.max_candidates = 7;
  EXPECT_EQ(PriorCandidateCount(c, p), 7);
}

// A library of 10,000 policies of the office domain whose goals are spread
// over every free cell except Omega's room, plus 100 of another domain:
// the default request (table2, K_s = 100) and the bandit run on the four
// nearest and pick a policy whose goal is next to Omega's room, and reuse
// it to better effect than learning from scratch (the paper's Figure 6
// at N = 400).
TEST(LibraryPriorTest, TenThousandPoliciesSelectANearPolicyWithTheDefaultRequest) {
  const GridMap& map = OfficeMap();
  const std::vector<int> dist = GoalDistances(map, OfficeTaskOmega());
  std::vector<int> cells;
  for (const int c : map.free_cells()) {
    const Cell cell = map.CellAt(c);
    const bool omega_room = cell.x >= 9 && cell.x <= 15 && cell.y >= 12 && cell.y <= 19;
    if (!omega_room) cells.push_back(c);
  }
  std::vector<LibraryEntry> library;
  Rng rng = MakeRng(10000, 0);
  for (int k = 0; k < 10000; ++k) {
    const Cell goal = map.CellAt(cells[UniformIndex(rng, cells.size())]);
    library.push_back(Entry(absl::StrCat("p", k), {goal}));
  }
  for (int k = 0; k < 100; ++k) library.push_back(Entry("elsewhere", {{1, 1}}, 1000));
  int nearest = 1 << 30;
  for (const LibraryEntry& e : library) {
    if (e.num_states == 504) nearest = std::min(nearest, dist[map.Index(e.goals[0])]);
  }

  // Only the considered policies are ever loaded, and learned here.
  std::map<int, std::unique_ptr<QTable>> loaded;
  const PolicyLoader load = [&](int entry) -> absl::StatusOr<const QTable*> {
    auto env = Environment::Create(map, Task{"past", library[entry].goals});
    if (!env.ok()) return env.status();
    auto& slot = loaded[entry];
    slot = std::make_unique<QTable>(LearnConvergedPolicy(*env, 500 + entry));
    return slot.get();
  };
  for (const MethodKind kind : {MethodKind::kTable2, MethodKind::kBandit}) {
    MethodConfig config;
    config.kind = kind;
    Environment env = testing::OmegaEnvironment();
    Rng run_rng = MakeRng(1, 0);
    auto r = RunOnLibrary(env, OfficeTaskOmega(), library, load, config, PriorConfig{}, run_rng);
    ASSERT_TRUE(r.ok()) << r.status();
    EXPECT_EQ(r->prior.library_size, 10100);
    EXPECT_EQ(r->prior.other_domain, 100);
    ASSERT_EQ(r->prior.considered.size(), 4u);
    EXPECT_EQ(r->prior.not_considered, 9996);
    for (const RankedEntry& c : r->prior.considered) EXPECT_EQ(c.goal_distance, nearest);
    ASSERT_GE(r->run.chosen, 0);
    const LibraryEntry& chosen = library[r->prior.considered[r->run.chosen].entry];
    EXPECT_LE(dist[map.Index(chosen.goals[0])], nearest);
    // Reuse pays: over the first 400 trials the run gains far more than
    // learning from scratch on the same seed.
    MethodConfig scratch;
    scratch.kind = MethodKind::kScratch;
    Rng scratch_rng = MakeRng(1, 0);
    auto s = (*MakeMethod(scratch))->Run(env, {}, scratch_rng);
    ASSERT_TRUE(s.ok());
    double run_gain = 0, scratch_gain = 0;
    for (int k = 0; k < 400; ++k) {
      run_gain += r->run.trials[k].gain;
      scratch_gain += s->trials[k].gain;
    }
    EXPECT_GT(run_gain, 1.5 * scratch_gain) << MethodKindName(kind);
  }
}

}  // namespace
}  // namespace policy_reuse
