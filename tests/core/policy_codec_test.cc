// Policy codecs: exact round-trips and rejection of damaged input.
#include "common/policy_codec.h"

#include <bit>
#include <cmath>
#include <cstdint>
#include <iterator>
#include <limits>
#include <string>

#include "absl/strings/str_cat.h"
#include "common/q_table.h"
#include "common/random.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "nlohmann/json.hpp"

namespace policy_reuse {
namespace {

using ::testing::HasSubstr;

// Values of every kind: signs, tiny and huge magnitudes, subnormals,
// integers, zeros, and plain Q values.
QTable VariedTable(int num_states, uint64_t seed) {
  Rng rng = MakeRng(seed, 0);
  QTable q(num_states);
  const double specials[] = {0.0,
                             -0.0,
                             1.0,
                             -1.0,
                             0.1,
                             1.0 / 3,
                             std::numeric_limits<double>::min(),
                             std::numeric_limits<double>::denorm_min(),
                             -std::numeric_limits<double>::denorm_min(),
                             std::numeric_limits<double>::max(),
                             std::numeric_limits<double>::lowest(),
                             std::numeric_limits<double>::epsilon(),
                             1e-300,
                             -1e300,
                             123456789012345678.0,
                             0.95 * 0.95 * 0.95};
  size_t i = 0;
  for (double& v : q.mutable_values()) {
    if (i < std::size(specials)) {
      v = specials[i];
    } else {
      switch (UniformIndex(rng, 3)) {
        case 0:
          v = UniformIn(rng, -1, 1);
          break;
        case 1:  // Any magnitude: random exponent.
          v = std::ldexp(UniformIn(rng, -1, 1), static_cast<int>(UniformIndex(rng, 2000)) - 1000);
          break;
        default: {  // Random bit pattern, when finite.
          const double d = std::bit_cast<double>(rng());
          v = std::isfinite(d) ? d : 0.5;
        }
      }
    }
    ++i;
  }
  return q;
}

void ExpectBitIdentical(const QTable& a, const QTable& b) {
  ASSERT_EQ(a.num_states(), b.num_states());
  ASSERT_EQ(a.values().size(), b.values().size());
  for (size_t i = 0; i < a.values().size(); ++i) {
    ASSERT_EQ(std::bit_cast<uint64_t>(a.values()[i]), std::bit_cast<uint64_t>(b.values()[i]))
        << "value " << i << ": " << a.values()[i] << " vs " << b.values()[i];
  }
}

TEST(Crc32Test, CheckValue) {
  EXPECT_EQ(Crc32("123456789"), 0xCBF43926u);
  EXPECT_EQ(Crc32(""), 0u);
  EXPECT_EQ(Crc32("a"), 0xE8B7BE43u);
  EXPECT_EQ(Crc32("The quick brown fox jumps over the lazy dog"), 0x414FA339u);
}

// The bit-at-a-time definition, against the eight-bytes-at-a-time code:
// every length around the 8-byte steps, at every alignment.
uint32_t ReferenceCrc32(absl::string_view bytes) {
  uint32_t crc = 0xFFFFFFFFu;
  for (const char ch : bytes) {
    crc ^= static_cast<uint8_t>(ch);
    for (int k = 0; k < 8; ++k) crc = (crc & 1) ? 0xEDB88320u ^ (crc >> 1) : crc >> 1;
  }
  return crc ^ 0xFFFFFFFFu;
}

TEST(Crc32Test, MatchesTheDefinitionAtEveryLengthAndAlignment) {
  Rng rng = MakeRng(5, 6);
  std::string bytes(300, '\0');
  for (char& c : bytes) c = static_cast<char>(UniformIndex(rng, 256));
  for (size_t start = 0; start < 8; ++start) {
    for (size_t n = 0; start + n <= bytes.size(); ++n) {
      const absl::string_view v = absl::string_view(bytes).substr(start, n);
      ASSERT_EQ(Crc32(v), ReferenceCrc32(v)) << "start " << start << ", length " << n;
    }
  }
}

TEST(BinaryCodecTest, RoundTripsExactly) {
  for (const int states : {1, 7, 504}) {
    const QTable q = VariedTable(states, states);
    const std::string bytes = EncodeQTableBinary(q);
    EXPECT_EQ(bytes.size(), 16 + 32u * states + 4);
    auto decoded = DecodeQTableBinary(bytes);
    ASSERT_TRUE(decoded.ok()) << decoded.status();
    ExpectBitIdentical(*decoded, q);
    EXPECT_EQ(EncodeQTableBinary(*decoded), bytes);
  }
}

TEST(BinaryCodecTest, LayoutIsAsDocumented) {
  QTable q(2);
  q.at(0, 0) = 1.0;   // 0x3FF0000000000000
  q.at(1, 3) = -2.0;  // 0xC000000000000000
  const std::string b = EncodeQTableBinary(q);
  ASSERT_EQ(b.size(), 16u + 64 + 4);
  EXPECT_EQ(b.substr(0, 4), "PRQT");
  EXPECT_EQ(b.substr(4, 4), std::string("\x01\0\0\0", 4));   // version 1
  EXPECT_EQ(b.substr(8, 4), std::string("\x02\0\0\0", 4));   // 2 states
  EXPECT_EQ(b.substr(12, 4), std::string("\x04\0\0\0", 4));  // 4 actions
  EXPECT_EQ(b.substr(16, 8), std::string("\0\0\0\0\0\0\xF0\x3F", 8));
  EXPECT_EQ(b.substr(16 + 7 * 8, 8), std::string("\0\0\0\0\0\0\0\xC0", 8));
  const uint32_t crc = Crc32(absl::string_view(b).substr(0, b.size() - 4));
  for (int i = 0; i < 4; ++i) {
    EXPECT_EQ(static_cast<uint8_t>(b[b.size() - 4 + i]), (crc >> (8 * i)) & 0xff) << i;
  }
}

TEST(BinaryCodecTest, EveryCorruptedByteIsRejected) {
  const std::string good = EncodeQTableBinary(VariedTable(5, 1));
  for (size_t i = 0; i < good.size(); ++i) {
    for (const uint8_t flip : {0x01, 0x80, 0xFF}) {
      std::string bad = good;
      bad[i] = static_cast<char>(static_cast<uint8_t>(bad[i]) ^ flip);
      auto decoded = DecodeQTableBinary(bad);
      ASSERT_FALSE(decoded.ok()) << "byte " << i << " flip " << int{flip};
      if (i >= 16) {
        // Values and checksum: the CRC catches it.
        EXPECT_EQ(decoded.status().code(), absl::StatusCode::kDataLoss) << i;
        EXPECT_THAT(std::string(decoded.status().message()), HasSubstr("checksum"));
      } else {
        EXPECT_TRUE(decoded.status().code() == absl::StatusCode::kInvalidArgument ||
                    decoded.status().code() == absl::StatusCode::kDataLoss)
            << i << " " << decoded.status();
      }
    }
  }
}

TEST(BinaryCodecTest, TruncatedOrExtendedIsRejected) {
  const std::string good = EncodeQTableBinary(VariedTable(3, 2));
  for (size_t n = 0; n < good.size(); ++n) {
    auto decoded = DecodeQTableBinary(absl::string_view(good).substr(0, n));
    ASSERT_FALSE(decoded.ok()) << "length " << n;
    EXPECT_EQ(decoded.status().code(), absl::StatusCode::kInvalidArgument) << n;
  }
  auto longer = DecodeQTableBinary(good + std::string(1, '\0'));
  ASSERT_FALSE(longer.ok());
  EXPECT_THAT(
      std::string(longer.status().message()),
      HasSubstr(absl::StrCat("is ", good.size() + 1, " bytes; its header implies ", good.size())));
  auto cut = DecodeQTableBinary(good.substr(0, good.size() - 8));
  EXPECT_THAT(std::string(cut.status().message()), HasSubstr("its header implies"));
}

// Rewrites the checksum so that only the intended damage is seen.
std::string Reseal(std::string bytes) {
  const uint32_t crc = Crc32(absl::string_view(bytes).substr(0, bytes.size() - 4));
  for (int i = 0; i < 4; ++i)
    bytes[bytes.size() - 4 + i] = static_cast<char>((crc >> (8 * i)) & 0xff);
  return bytes;
}

void PutU32(std::string& bytes, size_t at, uint32_t v) {
  for (int i = 0; i < 4; ++i) bytes[at + i] = static_cast<char>((v >> (8 * i)) & 0xff);
}

void ExpectBinaryInvalid(const std::string& bytes, absl::string_view part) {
  auto decoded = DecodeQTableBinary(bytes);
  ASSERT_FALSE(decoded.ok()) << part;
  EXPECT_EQ(decoded.status().code(), absl::StatusCode::kInvalidArgument) << decoded.status();
  EXPECT_THAT(std::string(decoded.status().message()), HasSubstr(std::string(part)));
}

TEST(BinaryCodecTest, WrongMagicOrVersion) {
  const std::string good = EncodeQTableBinary(VariedTable(2, 3));
  std::string magic = good;
  magic[0] = 'X';
  ExpectBinaryInvalid(Reseal(magic), "missing 'PRQT' header");
  ExpectBinaryInvalid("PRQ", "missing 'PRQT' header");
  ExpectBinaryInvalid("{\"format\": \"policy-reuse/q-table\"}", "not a binary Q table");
  for (const uint32_t version : {0u, 2u, 0xFFFFFFFFu}) {
    std::string v = good;
    PutU32(v, 4, version);
    ExpectBinaryInvalid(Reseal(v), absl::StrCat("format version ", version));
  }
}

TEST(BinaryCodecTest, WrongSizesInHeader) {
  const std::string good = EncodeQTableBinary(VariedTable(2, 4));
  std::string actions = good;
  PutU32(actions, 12, 5);
  ExpectBinaryInvalid(Reseal(actions), "5 actions; expected 4");
  std::string zero = good;
  PutU32(zero, 8, 0);
  ExpectBinaryInvalid(Reseal(zero), "0 states");
  std::string huge = good;
  PutU32(huge, 8, kMaxPolicyStates + 1);
  ExpectBinaryInvalid(Reseal(huge), "states; expected 1 to");
  std::string max32 = good;
  PutU32(max32, 8, 0xFFFFFFFFu);
  ExpectBinaryInvalid(Reseal(max32), "states; expected 1 to");
  std::string three = good;
  PutU32(three, 8, 3);  // Claims 3 states but carries 2.
  ExpectBinaryInvalid(Reseal(three), "its header implies");
}

TEST(BinaryCodecTest, NonFiniteValuesAreRejected) {
  for (const double bad :
       {std::numeric_limits<double>::quiet_NaN(), std::numeric_limits<double>::infinity(),
        -std::numeric_limits<double>::infinity()}) {
    QTable q(3);
    q.at(2, 1) = bad;
    ExpectBinaryInvalid(EncodeQTableBinary(q), "Q table value 9 is not finite");
  }
}

TEST(JsonCodecTest, RoundTripsExactly) {
  for (const int states : {1, 7, 504}) {
    const QTable q = VariedTable(states, 100 + states);
    const std::string json = EncodeQTableJson(q);
    auto decoded = DecodeQTableJson(json);
    ASSERT_TRUE(decoded.ok()) << decoded.status();
    ExpectBitIdentical(*decoded, q);
    EXPECT_EQ(EncodeQTableJson(*decoded), json);
  }
}

TEST(JsonCodecTest, DocumentIsAsDocumented) {
  QTable q(3);
  q.at(0, 2) = 0.5;                 // Greedy: S.
  q.at(1, 1) = q.at(1, 3) = -0.25;  // N and S tie at 0: N.
  q.at(2, 3) = 1e-3;                // W.
  const nlohmann::json doc = nlohmann::json::parse(EncodeQTableJson(q));
  EXPECT_EQ(doc["format"], "policy-reuse/q-table");
  EXPECT_EQ(doc["version"], 1);
  EXPECT_EQ(doc["num_states"], 3);
  EXPECT_EQ(doc["num_actions"], 4);
  ASSERT_EQ(doc["q"].size(), 3u);
  EXPECT_EQ(doc["q"][0][2], 0.5);
  EXPECT_EQ(doc["q"][1][3], -0.25);
  // Lowest-numbered action on ties: state 1 has N = S = 0 as its maximum.
  EXPECT_EQ(doc["greedy"], "SNW");
}

void ExpectJsonInvalid(const std::string& json, absl::string_view part) {
  auto decoded = DecodeQTableJson(json);
  ASSERT_FALSE(decoded.ok()) << json;
  EXPECT_EQ(decoded.status().code(), absl::StatusCode::kInvalidArgument) << decoded.status();
  EXPECT_THAT(std::string(decoded.status().message()), HasSubstr(std::string(part))) << json;
}

std::string Doc(const std::string& q, const std::string& extra = "") {
  return R"({"format": "policy-reuse/q-table", "version": 1, "num_actions": 4, "q": )" + q + extra +
         "}";
}

TEST(JsonCodecTest, AcceptsMinimalDocument) {
  auto q = DecodeQTableJson(Doc("[[1, 2, 3, -4.5], [0, 0, 0, 1e-310]]"));
  ASSERT_TRUE(q.ok()) << q.status();
  EXPECT_EQ(q->num_states(), 2);
  EXPECT_EQ(q->at(0, 3), -4.5);
  EXPECT_EQ(q->at(1, 3), 1e-310);
  // "greedy" is ignored, even when it disagrees.
  EXPECT_TRUE(DecodeQTableJson(Doc("[[1, 2, 3, 4]]", R"(, "greedy": "NNNN")")).ok());
}

TEST(JsonCodecTest, CorruptedDocumentsAreRejected) {
  const std::string good = EncodeQTableJson(VariedTable(3, 5));
  ExpectJsonInvalid(good.substr(0, good.size() / 2), "does not parse");
  ExpectJsonInvalid(good.substr(0, good.size() - 1), "does not parse");
  ExpectJsonInvalid("", "does not parse");
  ExpectJsonInvalid("[1, 2]", "must be an object");
  ExpectJsonInvalid("PRQT", "does not parse");
  std::string garbled = good;
  garbled[good.find("[[") + 1] = '{';
  EXPECT_FALSE(DecodeQTableJson(garbled).ok());
}

TEST(JsonCodecTest, WrongFormatOrVersion) {
  ExpectJsonInvalid(R"({"version": 1, "q": [[0, 0, 0, 0]]})", "needs \"format\"");
  ExpectJsonInvalid(R"({"format": "other", "version": 1, "q": [[0, 0, 0, 0]]})",
                    "\"format\": \"policy-reuse/q-table\"");
  ExpectJsonInvalid(R"({"format": "policy-reuse/q-table", "q": [[0, 0, 0, 0]]})",
                    "needs \"version\": 1");
  ExpectJsonInvalid(R"({"format": "policy-reuse/q-table", "version": 2, "q": [[0, 0, 0, 0]]})",
                    "needs \"version\": 1");
  ExpectJsonInvalid(R"({"format": "policy-reuse/q-table", "version": "1", "q": [[0, 0, 0, 0]]})",
                    "needs \"version\": 1");
}

TEST(JsonCodecTest, WrongShapeIsRejected) {
  ExpectJsonInvalid(Doc("[[0, 0, 0]]"), "row 0 must be an array of 4 numbers");
  ExpectJsonInvalid(Doc("[[0, 0, 0, 0], [0, 0, 0, 0, 0]]"), "row 1 must be an array of 4");
  ExpectJsonInvalid(Doc("[[0, 0, 0, 0], 5]"), "row 1 must be an array");
  ExpectJsonInvalid(Doc("[[0, 0, \"x\", 0]]"), "row 0 entry 2 is not a number");
  ExpectJsonInvalid(Doc("[[0, 0, 0, null]]"), "row 0 entry 3 is not a number");
  ExpectJsonInvalid(Doc("[]"), "0 states; expected 1 to");
  ExpectJsonInvalid(Doc("{}"), "needs \"q\", an array of rows");
  ExpectJsonInvalid(R"({"format": "policy-reuse/q-table", "version": 1})", "needs \"q\"");
}

TEST(JsonCodecTest, WrongNumStatesIsRejected) {
  ExpectJsonInvalid(Doc("[[0, 0, 0, 0]]", R"(, "num_states": 2)"),
                    "says num_states 2 but \"q\" has 1 rows");
  ExpectJsonInvalid(Doc("[[0, 0, 0, 0], [0, 0, 0, 0]]", R"(, "num_states": 1)"), "num_states 1");
  ExpectJsonInvalid(Doc("[[0, 0, 0, 0]]", R"(, "num_states": "1")"), "num_states");
  EXPECT_TRUE(DecodeQTableJson(Doc("[[0, 0, 0, 0]]", R"(, "num_states": 1)")).ok());
}

TEST(JsonCodecTest, NonFiniteValuesAreRejected) {
  // JSON has no NaN or infinity; a literal beyond the double range would
  // overflow to one (the parser already refuses it).
  for (const char* rows : {"[[0, 0, 0, 0], [0, 1e999, 0, 0]]", "[[-1e400, 0, 0, 0]]"}) {
    auto decoded = DecodeQTableJson(Doc(rows));
    ASSERT_FALSE(decoded.ok()) << rows;
    EXPECT_EQ(decoded.status().code(), absl::StatusCode::kInvalidArgument);
  }
  ExpectJsonInvalid(Doc("[[NaN, 0, 0, 0]]"), "does not parse");
  ExpectJsonInvalid(Doc("[[Infinity, 0, 0, 0]]"), "does not parse");
  // Encoding a NaN (written as null) must not decode to a number. (The NaN
  // is not the row's first value: see QTableTest.NaNRowHasValidGreedyAction.)
  QTable q(1);
  q.at(0, 1) = std::numeric_limits<double>::quiet_NaN();
  ExpectJsonInvalid(EncodeQTableJson(q), "row 0 entry 1 is not a number");
}

// A declared num_actions other than 4 is rejected, as in the binary form.
TEST(JsonCodecTest, RejectsWrongNumActions) {
  const std::string head =
      R"({"format": "policy-reuse/q-table", "version": 1, "q": [[0, 0, 0, 0]], )";
  ExpectJsonInvalid(head + R"("num_actions": 5})", "actions");
  ExpectJsonInvalid(head + R"("num_actions": 3})", "actions");
  ExpectJsonInvalid(head + R"("num_actions": "four"})", "actions");
}

}  // namespace
}  // namespace policy_reuse
