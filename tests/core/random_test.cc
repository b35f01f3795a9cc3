// The random streams: seeding as a pure function of (seed, stream), and the
// text form of a generator's state that checkpoints store.
#include "common/random.h"

#include <bitset>
#include <cstdint>
#include <locale>
#include <random>
#include <set>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "absl/strings/str_split.h"
#include "gtest/gtest.h"

namespace policy_reuse {
namespace {

// pcg64's LCG multiplier (O'Neill's published constant), the first field of
// every saved state.
constexpr char kPcg64Multiplier[] = "47026247687942121848144207491837523525";

TEST(MakeRngTest, IsAPureFunctionOfSeedAndStream) {
  Rng a = MakeRng(123, 4);
  Rng b = MakeRng(123, 4);
  EXPECT_TRUE(a == b);
  for (int i = 0; i < 1000; ++i) ASSERT_EQ(a(), b());
}

TEST(MakeRngTest, DistinctPairsGetDistinctStatesAndIncrements) {
  // Includes pairs that differ in one bit of either half, and swapped pairs.
  std::set<std::string> states;
  std::set<std::string> increments;
  std::set<uint64_t> first_outputs;
  int pairs = 0;
  for (const uint64_t seed : {0ull, 1ull, 2ull, 3ull, 1ull << 32, ~0ull}) {
    for (const uint64_t stream : {0ull, 1ull, 2ull, 3ull, 1ull << 32, ~0ull}) {
      Rng rng = MakeRng(seed, stream);
      const std::vector<std::string> fields = absl::StrSplit(SaveRngState(rng), ' ');
      ASSERT_EQ(fields.size(), 3u);
      increments.insert(fields[1]);
      states.insert(fields[2]);
      first_outputs.insert(rng());
      ++pairs;
    }
  }
  EXPECT_EQ(states.size(), static_cast<size_t>(pairs));
  EXPECT_EQ(increments.size(), static_cast<size_t>(pairs));
  EXPECT_EQ(first_outputs.size(), static_cast<size_t>(pairs));
}

TEST(MakeRngTest, NeighbouringStreamsLookIndependent) {
  // The experiments use streams 2r and 2r + 1 of one seed. Bits of two
  // independent streams agree half the time: over 64 x 20000 bits the
  // agreement has standard deviation 0.0005, so 0.49..0.51 is 20 of them.
  for (const auto& [s1, s2] : std::vector<std::pair<uint64_t, uint64_t>>{{0, 1}, {1, 2}, {6, 7}}) {
    Rng a = MakeRng(1, s1);
    Rng b = MakeRng(1, s2);
    long agree = 0;
    constexpr int kDraws = 20000;
    for (int i = 0; i < kDraws; ++i) agree += 64 - std::bitset<64>(a() ^ b()).count();
    const double fraction = static_cast<double>(agree) / (64.0 * kDraws);
    EXPECT_NEAR(fraction, 0.5, 0.01) << "streams " << s1 << " and " << s2;
  }
}

TEST(RngStateTest, SavedStateNamesTheEngineAndRoundTrips) {
  Rng a = MakeRng(9, 1);
  for (int i = 0; i < 777; ++i) a();
  const std::string state = SaveRngState(a);
  const std::vector<std::string> fields = absl::StrSplit(state, ' ');
  ASSERT_EQ(fields.size(), 3u);
  EXPECT_EQ(fields[0], kPcg64Multiplier);
  Rng b = MakeRng(2, 5);  // Another stream: the increment is restored too.
  ASSERT_TRUE(LoadRngState(state, b).ok());
  EXPECT_TRUE(a == b);
  EXPECT_EQ(SaveRngState(b), state);
  for (int i = 0; i < 1000; ++i) ASSERT_EQ(a(), b());
}

// A numpunct that groups digits in threes with an apostrophe, as some
// locales do.
class GroupingPunct : public std::numpunct<char> {
 protected:
  char do_thousands_sep() const override { return '\''; }
  std::string do_grouping() const override { return "\3"; }
};

TEST(RngStateTest, TextDoesNotDependOnTheGlobalLocale) {
  const Rng rng = MakeRng(3, 3);
  const std::string classic = SaveRngState(rng);
  const std::locale previous =
      std::locale::global(std::locale(std::locale::classic(), new GroupingPunct));
  std::ostringstream grouped;
  grouped << 1234567;
  const std::string under_grouping = SaveRngState(rng);
  Rng loaded;
  const bool loads = LoadRngState(under_grouping, loaded).ok();
  std::locale::global(previous);
  ASSERT_EQ(grouped.str(), "1'234'567");  // The locale is really in effect.
  EXPECT_EQ(under_grouping, classic);
  EXPECT_TRUE(loads);
  EXPECT_TRUE(loaded == rng);
}

TEST(RngStateTest, RejectsAnOldMersenneTwisterState) {
  // What checkpoints held before the engine changed to pcg64.
  std::mt19937_64 old(42);
  std::ostringstream text;
  text.imbue(std::locale::classic());
  text << old;
  Rng rng = MakeRng(1, 0);
  const Rng before = rng;
  const absl::Status s = LoadRngState(text.str(), rng);
  EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_TRUE(rng == before);  // A failed load leaves the generator alone.
}

TEST(RngStateTest, RejectsEverythingButTheExactForm) {
  const std::string state = SaveRngState(MakeRng(4, 4));
  const std::vector<std::string> f = absl::StrSplit(state, ' ');
  ASSERT_EQ(f.size(), 3u);
  const std::string two128 = "340282366920938463463374607431768211456";  // 2^128.
  const std::string max128 = "340282366920938463463374607431768211455";  // 2^128 - 1.
  const std::vector<std::string> bad = {
      "",
      "not a state",
      state.substr(0, state.size() / 2),
      state + " 7",
      state + " ",
      " " + state,
      state + "\n",
      f[0] + "  " + f[1] + " " + f[2],
      f[0] + " " + f[1],
      f[0] + " 0" + f[1] + " " + f[2],             // Leading zero.
      f[0] + " +" + f[1] + " " + f[2],             // Sign.
      f[0] + " " + f[1] + " " + two128,            // Does not fit 128 bits.
      f[0] + " " + f[1] + " 1" + max128,           // 40 digits.
      f[0] + " 2 " + f[2],                         // Even increment.
      "6364136223846793005 " + f[1] + " " + f[2],  // pcg32's multiplier.
      f[0] + " " + f[1] + " " + f[2].substr(1) + "x",
  };
  for (const std::string& text : bad) {
    Rng rng;
    EXPECT_EQ(LoadRngState(text, rng).code(), absl::StatusCode::kInvalidArgument)
        << "'" << text << "'";
  }
  Rng rng;
  EXPECT_TRUE(LoadRngState(f[0] + " 1 " + max128, rng).ok());  // Extremes are states.
  EXPECT_TRUE(LoadRngState(f[0] + " " + max128 + " 0", rng).ok());
}

}  // namespace
}  // namespace policy_reuse
