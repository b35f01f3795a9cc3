#include "client/qtable_file.h"

#include <array>
#include <bit>
#include <cmath>
#include <cstring>

#include "absl/strings/ascii.h"
#include "absl/strings/str_cat.h"
#include "nlohmann/json.hpp"

namespace prclient {
namespace {

namespace pb = ::policyreuse::v1;

constexpr char kMagic[4] = {'P', 'R', 'Q', 'T'};
constexpr uint32_t kVersion = 1;
constexpr size_t kHeaderBytes = 16;  // Magic and three u32s.
constexpr size_t kTrailerBytes = 4;  // The CRC.
constexpr char kJsonFormat[] = "policy-reuse/q-table";

uint32_t GetU32(absl::string_view in, size_t at) {
  uint32_t v = 0;
  for (int i = 0; i < 4; ++i) {
    v |= static_cast<uint32_t>(static_cast<uint8_t>(in[at + i])) << (8 * i);
  }
  return v;
}

double GetF64(absl::string_view in, size_t at) {
  uint64_t bits = 0;
  for (int i = 0; i < 8; ++i) {
    bits |= static_cast<uint64_t>(static_cast<uint8_t>(in[at + i])) << (8 * i);
  }
  return std::bit_cast<double>(bits);
}

absl::Status CheckShape(int64_t num_states, int64_t num_actions) {
  if (num_actions != kNumActions) {
    return absl::InvalidArgumentError(
        absl::StrCat("Q table has ", num_actions, " actions; expected ", kNumActions));
  }
  if (num_states < 1 || num_states > kMaxStates) {
    return absl::InvalidArgumentError(
        absl::StrCat("Q table has ", num_states, " states; expected 1 to ", kMaxStates));
  }
  return absl::OkStatus();
}

absl::Status NotFinite(int64_t state, int action) {
  return absl::InvalidArgumentError(
      absl::StrCat("Q table value at state ", state, " action ", action, " is not finite"));
}

}  // namespace

uint32_t Crc32(absl::string_view bytes) {
  static const std::array<uint32_t, 256> kTable = [] {
    std::array<uint32_t, 256> t{};
    for (uint32_t i = 0; i < 256; ++i) {
      uint32_t c = i;
      for (int k = 0; k < 8; ++k) c = (c & 1) ? 0xEDB88320u ^ (c >> 1) : c >> 1;
      t[i] = c;
    }
    return t;
  }();
  uint32_t crc = 0xFFFFFFFFu;
  for (const char ch : bytes) crc = kTable[(crc ^ static_cast<uint8_t>(ch)) & 0xff] ^ (crc >> 8);
  return crc ^ 0xFFFFFFFFu;
}

absl::StatusOr<pb::QTable> DecodeQTableFile(absl::string_view bytes) {
  // JSON may start with whitespace or a UTF-8 byte order mark; binary
  // always starts with the magic.
  absl::string_view text = bytes;
  if (text.substr(0, 3) == "\xEF\xBB\xBF") text.remove_prefix(3);
  text = absl::StripLeadingAsciiWhitespace(text);
  if (!text.empty() && text.front() == '{') return DecodeQTableJson(text);
  return DecodeQTableBinary(bytes);
}

absl::StatusOr<pb::QTable> DecodeQTableBinary(absl::string_view bytes) {
  if (bytes.size() < kHeaderBytes + kTrailerBytes ||
      std::memcmp(bytes.data(), kMagic, sizeof(kMagic)) != 0) {
    return absl::InvalidArgumentError(
        "not a Q table: neither JSON nor the binary form (no 'PRQT' header)");
  }
  const uint32_t version = GetU32(bytes, 4);
  if (version != kVersion) {
    return absl::InvalidArgumentError(absl::StrCat("binary Q table has format version ", version,
                                                   "; this client reads version ", kVersion));
  }
  const uint32_t num_states = GetU32(bytes, 8);
  const uint32_t num_actions = GetU32(bytes, 12);
  if (absl::Status s = CheckShape(num_states, num_actions); !s.ok()) return s;
  const size_t num_values = static_cast<size_t>(num_states) * kNumActions;
  const size_t expected = kHeaderBytes + num_values * sizeof(double) + kTrailerBytes;
  if (bytes.size() != expected) {
    return absl::InvalidArgumentError(
        absl::StrCat("binary Q table is ", bytes.size(), " bytes; its header implies ", expected));
  }
  if (Crc32(bytes.substr(0, expected - kTrailerBytes)) != GetU32(bytes, expected - kTrailerBytes)) {
    return absl::DataLossError("binary Q table checksum mismatch: the file is corrupt");
  }
  pb::QTable q;
  q.set_num_states(static_cast<int32_t>(num_states));
  q.mutable_values()->Reserve(static_cast<int>(num_values));
  for (size_t i = 0; i < num_values; ++i) {
    const double v = GetF64(bytes, kHeaderBytes + i * sizeof(double));
    if (!std::isfinite(v)) return NotFinite(i / kNumActions, i % kNumActions);
    q.add_values(v);
  }
  return q;
}

absl::StatusOr<pb::QTable> DecodeQTableJson(absl::string_view text) {
  const nlohmann::json doc = nlohmann::json::parse(text.begin(), text.end(), /*cb=*/nullptr,
                                                   /*allow_exceptions=*/false);
  if (doc.is_discarded()) return absl::InvalidArgumentError("Q table JSON does not parse");
  if (!doc.is_object()) return absl::InvalidArgumentError("Q table JSON must be an object");
  const auto format = doc.find("format");
  if (format == doc.end() || *format != kJsonFormat) {
    return absl::InvalidArgumentError(
        absl::StrCat("Q table JSON needs \"format\": \"", kJsonFormat, "\""));
  }
  const auto version = doc.find("version");
  if (version == doc.end() || !version->is_number_integer() || *version != kVersion) {
    return absl::InvalidArgumentError(absl::StrCat("Q table JSON needs \"version\": ", kVersion));
  }
  const auto rows = doc.find("q");
  if (rows == doc.end() || !rows->is_array()) {
    return absl::InvalidArgumentError("Q table JSON needs \"q\", an array of rows");
  }
  const auto actions = doc.find("num_actions");
  if (actions != doc.end() && (!actions->is_number_integer() || *actions != kNumActions)) {
    return absl::InvalidArgumentError(
        absl::StrCat("Q table JSON has num_actions ", actions->dump(), "; expected ", kNumActions));
  }
  const int64_t num_states = static_cast<int64_t>(rows->size());
  if (absl::Status s = CheckShape(num_states, kNumActions); !s.ok()) return s;
  const auto declared = doc.find("num_states");
  if (declared != doc.end() && (!declared->is_number_integer() || *declared != num_states)) {
    return absl::InvalidArgumentError(absl::StrCat(
        "Q table JSON says num_states ", declared->dump(), " but \"q\" has ", num_states, " rows"));
  }
  pb::QTable q;
  q.set_num_states(static_cast<int32_t>(num_states));
  q.mutable_values()->Reserve(static_cast<int>(num_states * kNumActions));
  for (int64_t s = 0; s < num_states; ++s) {
    const nlohmann::json& row = (*rows)[s];
    if (!row.is_array() || row.size() != kNumActions) {
      return absl::InvalidArgumentError(
          absl::StrCat("Q table JSON row ", s, " must be an array of ", kNumActions, " numbers"));
    }
    for (int a = 0; a < kNumActions; ++a) {
      if (!row[a].is_number()) {
        return absl::InvalidArgumentError(
            absl::StrCat("Q table JSON row ", s, " entry ", a, " is not a number"));
      }
      const double v = row[a].get<double>();
      if (!std::isfinite(v)) return NotFinite(s, a);
      q.add_values(v);
    }
  }
  return q;
}

}  // namespace prclient
