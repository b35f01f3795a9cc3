#include "common/policy_codec.h"

#include <array>
#include <bit>
#include <cmath>
#include <cstring>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "nlohmann/json.hpp"

namespace policy_reuse {
namespace {

constexpr char kMagic[4] = {'P', 'R', 'Q', 'T'};
constexpr char kJsonFormat[] = "policy-reuse/q-table";
constexpr size_t kHeaderBytes = 16;

void PutU32(std::string& out, uint32_t v) {
  for (int i = 0; i < 4; ++i) out.push_back(static_cast<char>((v >> (8 * i)) & 0xff));
}

uint32_t GetU32(absl::string_view in, size_t at) {
  uint32_t v = 0;
  for (int i = 0; i < 4; ++i)
    v |= static_cast<uint32_t>(static_cast<uint8_t>(in[at + i])) << (8 * i);
  return v;
}

// Appends `values` as little-endian doubles, the format's byte order.
void PutF64s(std::string& out, const std::vector<double>& values) {
  if constexpr (std::endian::native == std::endian::little) {
    // Already laid out as stored.
    const size_t at = out.size();
    out.resize(at + values.size() * 8);
    std::memcpy(out.data() + at, values.data(), values.size() * 8);
  } else {
    for (const double d : values) {
      const auto bits = std::bit_cast<uint64_t>(d);
      for (int i = 0; i < 8; ++i) out.push_back(static_cast<char>((bits >> (8 * i)) & 0xff));
    }
  }
}

// Reads `n` little-endian doubles from `in` at byte `at` into `out`.
void GetF64s(absl::string_view in, size_t at, size_t n, double* out) {
  if constexpr (std::endian::native == std::endian::little) {
    std::memcpy(out, in.data() + at, n * 8);
  } else {
    for (size_t k = 0; k < n; ++k) {
      uint64_t bits = 0;
      for (int i = 0; i < 8; ++i) {
        bits |= static_cast<uint64_t>(static_cast<uint8_t>(in[at + k * 8 + i])) << (8 * i);
      }
      out[k] = std::bit_cast<double>(bits);
    }
  }
}

absl::Status CheckSize(int64_t num_states, int64_t num_actions) {
  if (num_actions != kNumActions) {
    return absl::InvalidArgumentError(
        absl::StrCat("Q table has ", num_actions, " actions; expected ", kNumActions));
  }
  if (num_states < 1 || num_states > kMaxPolicyStates) {
    return absl::InvalidArgumentError(
        absl::StrCat("Q table has ", num_states, " states; expected 1 to ", kMaxPolicyStates));
  }
  return absl::OkStatus();
}

absl::Status NonFinite(size_t index) {
  return absl::InvalidArgumentError(absl::StrCat("Q table value ", index, " is not finite"));
}

}  // namespace

uint32_t Crc32(absl::string_view bytes) {
  // Slicing-by-8 (Intel's, as in zlib): eight bytes per step through eight
  // tables instead of one byte through one. Q tables are large (32 MiB for
  // a 1024x1024 domain) and checked on every store read, so the bytewise
  // loop was most of a big job's time outside learning.
  static const auto tables = [] {
    std::array<std::array<uint32_t, 256>, 8> t{};
    for (uint32_t i = 0; i < 256; ++i) {
      uint32_t c = i;
      for (int k = 0; k < 8; ++k) c = (c & 1) ? 0xEDB88320u ^ (c >> 1) : c >> 1;
      t[0][i] = c;
    }
    for (uint32_t i = 0; i < 256; ++i) {
      for (int k = 1; k < 8; ++k) t[k][i] = (t[k - 1][i] >> 8) ^ t[0][t[k - 1][i] & 0xff];
    }
    return t;
  }();
  const auto* p = reinterpret_cast<const unsigned char*>(bytes.data());
  size_t n = bytes.size();
  uint32_t crc = 0xFFFFFFFFu;
  for (; n >= 8; p += 8, n -= 8) {
    // Little-endian loads, whatever the host's order.
    const uint32_t lo = (p[0] | p[1] << 8 | p[2] << 16 | static_cast<uint32_t>(p[3]) << 24) ^ crc;
    const uint32_t hi = p[4] | p[5] << 8 | p[6] << 16 | static_cast<uint32_t>(p[7]) << 24;
    crc = tables[7][lo & 0xff] ^ tables[6][(lo >> 8) & 0xff] ^ tables[5][(lo >> 16) & 0xff] ^
          tables[4][lo >> 24] ^ tables[3][hi & 0xff] ^ tables[2][(hi >> 8) & 0xff] ^
          tables[1][(hi >> 16) & 0xff] ^ tables[0][hi >> 24];
  }
  for (; n > 0; ++p, --n) crc = tables[0][(crc ^ *p) & 0xff] ^ (crc >> 8);
  return crc ^ 0xFFFFFFFFu;
}

uint32_t QTableChecksum(absl::string_view binary) {
  if (binary.size() < 4) return 0;
  return Crc32(binary.substr(0, binary.size() - 4));
}

uint32_t QTableChecksumTrailer(absl::string_view binary) {
  if (binary.size() < 4) return 0;
  return GetU32(binary, binary.size() - 4);
}

std::string EncodeQTableBinary(const QTable& q) {
  std::string out(kMagic, 4);
  out.reserve(kHeaderBytes + q.values().size() * 8 + 4);
  PutU32(out, kPolicyFormatVersion);
  PutU32(out, static_cast<uint32_t>(q.num_states()));
  PutU32(out, kNumActions);
  PutF64s(out, q.values());
  PutU32(out, Crc32(out));
  return out;
}

absl::StatusOr<QTable> DecodeQTableBinary(absl::string_view bytes) {
  if (bytes.size() < kHeaderBytes + 4 || std::memcmp(bytes.data(), kMagic, 4) != 0) {
    return absl::InvalidArgumentError("not a binary Q table (missing 'PRQT' header)");
  }
  const uint32_t version = GetU32(bytes, 4);
  if (version != kPolicyFormatVersion) {
    return absl::InvalidArgumentError(absl::StrCat("binary Q table has format version ", version,
                                                   "; this build reads version ",
                                                   kPolicyFormatVersion));
  }
  const uint32_t num_states = GetU32(bytes, 8);
  const uint32_t num_actions = GetU32(bytes, 12);
  if (auto s = CheckSize(num_states, num_actions); !s.ok()) return s;
  const size_t values = static_cast<size_t>(num_states) * kNumActions;
  const size_t expected = kHeaderBytes + values * 8 + 4;
  if (bytes.size() != expected) {
    return absl::InvalidArgumentError(
        absl::StrCat("binary Q table is ", bytes.size(), " bytes; its header implies ", expected));
  }
  const uint32_t stored_crc = GetU32(bytes, expected - 4);
  if (Crc32(bytes.substr(0, expected - 4)) != stored_crc) {
    return absl::DataLossError("binary Q table checksum mismatch: the data is corrupt");
  }
  QTable q(static_cast<int>(num_states));
  double* out = q.mutable_values().data();
  GetF64s(bytes, kHeaderBytes, values, out);
  // One pass with no early exit (vectorizes), then the first bad index.
  bool all_finite = true;
  for (size_t i = 0; i < values; ++i) all_finite &= std::isfinite(out[i]);
  if (!all_finite) {
    for (size_t i = 0; i < values; ++i) {
      if (!std::isfinite(out[i])) return NonFinite(i);
    }
  }
  return q;
}

std::string EncodeQTableJson(const QTable& q) {
  static constexpr char kLetters[kNumActions] = {'N', 'E', 'S', 'W'};
  nlohmann::json rows = nlohmann::json::array();
  std::string greedy;
  const std::vector<Action> actions = q.GreedyActions();
  for (int s = 0; s < q.num_states(); ++s) {
    rows.push_back({q.at(s, 0), q.at(s, 1), q.at(s, 2), q.at(s, 3)});
    greedy.push_back(kLetters[actions[s]]);
  }
  nlohmann::json doc = {{"format", kJsonFormat},        {"version", kPolicyFormatVersion},
                        {"num_states", q.num_states()}, {"num_actions", kNumActions},
                        {"q", std::move(rows)},         {"greedy", greedy}};
  return doc.dump();
}

absl::StatusOr<QTable> DecodeQTableJson(absl::string_view json) {
  const nlohmann::json doc =
      nlohmann::json::parse(json.begin(), json.end(), nullptr, /*allow_exceptions=*/false);
  if (doc.is_discarded()) return absl::InvalidArgumentError("Q table JSON does not parse");
  if (!doc.is_object()) return absl::InvalidArgumentError("Q table JSON must be an object");
  const auto format = doc.find("format");
  if (format == doc.end() || !format->is_string() || *format != kJsonFormat) {
    return absl::InvalidArgumentError(
        absl::StrCat("Q table JSON needs \"format\": \"", kJsonFormat, "\""));
  }
  const auto version = doc.find("version");
  if (version == doc.end() || !version->is_number_unsigned() || *version != kPolicyFormatVersion) {
    return absl::InvalidArgumentError(
        absl::StrCat("Q table JSON needs \"version\": ", kPolicyFormatVersion));
  }
  const auto actions = doc.find("num_actions");
  if (actions != doc.end() && (!actions->is_number_integer() || *actions != kNumActions)) {
    return absl::InvalidArgumentError(absl::StrCat("Q table JSON says num_actions ",
                                                   actions->dump(), "; expected ", kNumActions));
  }
  const auto rows = doc.find("q");
  if (rows == doc.end() || !rows->is_array()) {
    return absl::InvalidArgumentError("Q table JSON needs \"q\", an array of rows");
  }
  if (auto s = CheckSize(static_cast<int64_t>(rows->size()), kNumActions); !s.ok()) return s;
  const auto declared = doc.find("num_states");
  if (declared != doc.end() && (!declared->is_number_integer() || *declared != rows->size())) {
    return absl::InvalidArgumentError(absl::StrCat("Q table JSON says num_states ",
                                                   declared->dump(), " but \"q\" has ",
                                                   rows->size(), " rows"));
  }
  QTable q(static_cast<int>(rows->size()));
  for (size_t s = 0; s < rows->size(); ++s) {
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
      if (!std::isfinite(v)) return NonFinite(s * kNumActions + a);
      q.at(static_cast<int>(s), a) = v;
    }
  }
  return q;
}

}  // namespace policy_reuse
