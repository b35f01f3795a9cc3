// GridMap: parsing the office map, validation errors, text round-trip.
#include "common/grid_map.h"

#include <string>

#include "absl/strings/str_cat.h"
#include "common/office.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"

namespace policy_reuse {
namespace {

using ::testing::HasSubstr;

TEST(GridMapTest, OfficeMapHasPaperSize) {
  const GridMap& map = OfficeMap();
  EXPECT_EQ(map.width(), 24);
  EXPECT_EQ(map.height(), 21);
  EXPECT_EQ(map.num_cells(), 504);
  // Counted by hand from the drawing in common/office.cc.
  EXPECT_EQ(map.free_cells().size(), 353u);
}

TEST(GridMapTest, OfficeMapWallsAndFreeCells) {
  const GridMap& map = OfficeMap();
  // Border.
  for (int x = 0; x < 24; ++x) {
    EXPECT_TRUE(map.IsWall(x, 0)) << x;
    EXPECT_TRUE(map.IsWall(x, 20)) << x;
  }
  for (int y = 0; y < 21; ++y) {
    EXPECT_TRUE(map.IsWall(0, y)) << y;
    EXPECT_TRUE(map.IsWall(23, y)) << y;
  }
  // Room interiors, inner walls and doors.
  EXPECT_FALSE(map.IsWall(1, 1));
  EXPECT_TRUE(map.IsWall(8, 1));   // Wall between the upper-left and upper-middle rooms...
  EXPECT_FALSE(map.IsWall(8, 4));  // ...with its door.
  EXPECT_TRUE(map.IsWall(16, 4));
  EXPECT_FALSE(map.IsWall(16, 5));
  EXPECT_FALSE(map.IsWall(3, 8));  // Doors from the upper rooms to the corridor.
  EXPECT_TRUE(map.IsWall(4, 8));
  EXPECT_FALSE(map.IsWall(13, 8));
  EXPECT_FALSE(map.IsWall(21, 8));
  EXPECT_FALSE(map.IsWall(5, 11));  // Doors from the corridor to the lower rooms.
  EXPECT_FALSE(map.IsWall(14, 11));
  EXPECT_FALSE(map.IsWall(20, 11));
  EXPECT_TRUE(map.IsWall(8, 15));
  EXPECT_FALSE(map.IsWall(16, 15));  // Door between the lower-middle and lower-right rooms.
  // The task goals are free cells.
  for (const Cell g : {Cell{12, 15}, Cell{18, 14}, Cell{21, 1}, Cell{1, 1}, Cell{10, 18}}) {
    EXPECT_FALSE(map.IsWall(g)) << g.x << "," << g.y;
  }
  // Outside the map counts as wall.
  EXPECT_TRUE(map.IsWall(-1, 5));
  EXPECT_TRUE(map.IsWall(24, 5));
  EXPECT_TRUE(map.IsWall(5, 21));
  EXPECT_FALSE(map.InBounds(Cell{24, 0}));
}

TEST(GridMapTest, IndexAndCellAtAreInverse) {
  const GridMap& map = OfficeMap();
  EXPECT_EQ(map.Index(Cell{0, 0}), 0);
  EXPECT_EQ(map.Index(Cell{5, 2}), 2 * 24 + 5);
  for (int i = 0; i < map.num_cells(); ++i) EXPECT_EQ(map.Index(map.CellAt(i)), i);
  for (const int s : map.free_cells()) EXPECT_FALSE(map.IsWall(map.CellAt(s)));
}

TEST(GridMapTest, ToTextRoundTrips) {
  const GridMap& map = OfficeMap();
  EXPECT_EQ(map.ToText(), std::string(OfficeMapText()));
  auto again = GridMap::Parse(map.ToText());
  ASSERT_TRUE(again.ok()) << again.status();
  EXPECT_EQ(again->ToText(), map.ToText());
  EXPECT_EQ(again->free_cells(), map.free_cells());
}

TEST(GridMapTest, AcceptsCrlfAndMissingTrailingNewline) {
  auto crlf = GridMap::Parse("####\r\n#..#\r\n####\r\n");
  ASSERT_TRUE(crlf.ok()) << crlf.status();
  EXPECT_EQ(crlf->ToText(), "####\n#..#\n####\n");
  auto bare = GridMap::Parse("####\n#..#\n####");
  ASSERT_TRUE(bare.ok()) << bare.status();
  EXPECT_EQ(bare->ToText(), "####\n#..#\n####\n");
}

void ExpectInvalid(absl::string_view text, absl::string_view message_part) {
  auto map = GridMap::Parse(text);
  ASSERT_FALSE(map.ok()) << "accepted:\n" << text;
  EXPECT_EQ(map.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(std::string(map.status().message()), HasSubstr(std::string(message_part)));
}

TEST(GridMapTest, RejectsRaggedRows) {
  ExpectInvalid("#####\n#...#\n#..#\n#####\n", "row 2 has 4 cells but row 0 has 5");
  ExpectInvalid("#####\n#...#\n#...##\n#####\n", "all rows must be the same width");
  ExpectInvalid("#####\n\n#####\n", "row 1 has 0 cells");
}

TEST(GridMapTest, RejectsUnknownCharacters) {
  ExpectInvalid("#####\n#.G.#\n#####\n", "unknown character 'G' at column 2, row 1");
  ExpectInvalid("#####\n#. .#\n#####\n", "unknown character ' '");
}

TEST(GridMapTest, RejectsMapWithoutFreeCell) { ExpectInvalid("###\n###\n###\n", "no free cell"); }

TEST(GridMapTest, RejectsOpenBorder) {
  ExpectInvalid("#.##\n#..#\n####\n", "border is open at column 1, row 0");
  ExpectInvalid("####\n#...\n####\n", "border is open at column 3, row 1");
  ExpectInvalid("####\n#..#\n#.##\n", "border is open at column 1, row 2");
  ExpectInvalid("####\n...#\n####\n", "border is open at column 0, row 1");
}

TEST(GridMapTest, RejectsEmptyMap) {
  ExpectInvalid("", "empty");
  ExpectInvalid("\n\n", "empty");
}

TEST(GridMapTest, RejectsTooSmallMap) { ExpectInvalid("##\n##\n", "at least 3x3"); }

TEST(GridMapTest, RejectsTooBigMap) {
  const int side = GridMap::kMaxSide + 1;
  const std::string wall(side, '#');
  const std::string inner = absl::StrCat("#", std::string(side - 2, '.'), "#");
  ExpectInvalid(absl::StrCat(wall, "\n", inner, "\n", wall, "\n"),
                absl::StrCat("neither side may exceed ", GridMap::kMaxSide));
  std::string tall = wall.substr(0, 3) + "\n";
  for (int y = 1; y < side - 1; ++y) tall += "#.#\n";
  tall += "###\n";
  ExpectInvalid(tall, "neither side may exceed");
}

TEST(GridMapTest, AcceptsLargestMap) {
  const int side = GridMap::kMaxSide;
  const std::string wall(side, '#');
  const std::string inner = absl::StrCat("#", std::string(side - 2, '.'), "#");
  auto map = GridMap::Parse(absl::StrCat(wall, "\n", inner, "\n", wall, "\n"));
  ASSERT_TRUE(map.ok()) << map.status();
  EXPECT_EQ(map->width(), side);
  EXPECT_EQ(map->free_cells().size(), static_cast<size_t>(side - 2));
}

}  // namespace
}  // namespace policy_reuse
