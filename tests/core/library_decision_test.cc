// PLPR's library-building rule (library_decision.h): the decision and its
// numbers, and, with PRQ on the office domain, a policy for a task far from
// the library is kept and a near-duplicate is not.
#include "common/library_decision.h"

#include <vector>

#include "common/office.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/core/office_library.h"

namespace policy_reuse {
namespace {

using ::testing::HasSubstr;

TEST(LibraryDecisionTest, RulesAndNumbers) {
  LibraryConfig novel{LibraryRule::kNovel, 0.5};
  LibraryDecision d = DecideLibrary(novel, {0.05, 0.12, 0.12}, 0.3);
  EXPECT_TRUE(d.keep);  // 0.12 < 0.5 * 0.3.
  EXPECT_EQ(d.max_past, 1);
  EXPECT_DOUBLE_EQ(d.max_past_w, 0.12);
  EXPECT_DOUBLE_EQ(d.threshold, 0.15);
  EXPECT_THAT(d.reason, HasSubstr("novel, kept"));
  d = DecideLibrary(novel, {0.15}, 0.3);
  EXPECT_FALSE(d.keep);  // Equal is not below.
  EXPECT_THAT(d.reason, HasSubstr("not novel"));
  d = DecideLibrary(novel, {}, 0.01);
  EXPECT_TRUE(d.keep);
  EXPECT_EQ(d.max_past, -1);
  d = DecideLibrary(novel, {}, 0.0);
  EXPECT_FALSE(d.keep);  // Nothing learned: 0 < 0 is false.
  d = DecideLibrary({LibraryRule::kNovel, 1.0}, {0.29}, 0.3);
  EXPECT_TRUE(d.keep);
  d = DecideLibrary({LibraryRule::kNovel, 0.0}, {0.0}, 0.3);
  EXPECT_FALSE(d.keep);
  EXPECT_TRUE(DecideLibrary({LibraryRule::kAlways, 0.5}, {0.9}, 0.1).keep);
  EXPECT_FALSE(DecideLibrary({LibraryRule::kNever, 0.5}, {}, 0.9).keep);

  EXPECT_TRUE(ValidateLibraryConfig({LibraryRule::kNovel, 1.0}).ok());
  EXPECT_THAT(std::string(ValidateLibraryConfig({LibraryRule::kNovel, 1.5}).message()),
              HasSubstr("delta"));
  EXPECT_FALSE(ValidateLibraryConfig({LibraryRule::kNovel, -0.1}).ok());
  for (const LibraryRule r : {LibraryRule::kAlways, LibraryRule::kNever, LibraryRule::kNovel}) {
    EXPECT_EQ(*ParseLibraryRule(LibraryRuleName(r)), r);
  }
  EXPECT_FALSE(ParseLibraryRule("sometimes").ok());
  EXPECT_EQ(LibraryConfig{}.rule, LibraryRule::kAlways);
  EXPECT_EQ(LibraryConfig{}.delta, 0.5);
}

LibraryDecision PrqDecision(const Task& task, const std::vector<const QTable*>& library,
                            uint64_t seed) {
  Environment env = *Environment::Create(OfficeMap(), task);
  MethodConfig config;
  config.kind = MethodKind::kPrq;
  Rng rng = MakeRng(seed, 0);
  auto run = (*MakeMethod(config))->Run(env, library, rng);
  EXPECT_TRUE(run.ok()) << run.status();
  return DecideLibraryForRun({LibraryRule::kNovel, 0.5}, *run);
}

TEST(LibraryDecisionTest, NovelKeepsAFarTaskAndRejectsANearDuplicate) {
  const std::vector<QTable>& past = testing::OfficePastPolicies();
  int far_kept = 0;
  int duplicate_kept = 0;
  constexpr int kSeeds = 5;
  for (int seed = 1; seed <= kSeeds; ++seed) {
    // Omega with a library of the two far corners' policies only.
    const LibraryDecision far = PrqDecision(OfficeTaskOmega(), {&past[1], &past[2]}, seed);
    far_kept += far.keep ? 1 : 0;
    // Omega_4 again, with its own policy in the library.
    const LibraryDecision duplicate = PrqDecision(OfficePastTask(4), {&past[3], &past[1]}, seed);
    duplicate_kept += duplicate.keep ? 1 : 0;
    EXPECT_EQ(duplicate.max_past, 0) << duplicate.reason;
  }
  EXPECT_EQ(far_kept, kSeeds);
  EXPECT_EQ(duplicate_kept, 0);
}

}  // namespace
}  // namespace policy_reuse
