#include "client/output.h"

#include <google/protobuf/util/json_util.h>

#include <algorithm>
#include <cassert>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_split.h"
#include "absl/time/clock.h"
#include "absl/time/time.h"
#include "nlohmann/json.hpp"

namespace prclient {
namespace {

constexpr char kColumnGap[] = "   ";

// Protobuf's printer gives exact, canonical values; nlohmann only lays them
// out (ordered_json keeps the field order of the proto).
nlohmann::ordered_json ToJsonValue(const google::protobuf::Message& message) {
  google::protobuf::util::JsonPrintOptions options;
  options.always_print_primitive_fields = true;
  std::string json;
  const auto status = google::protobuf::util::MessageToJsonString(message, &json, options);
  // Fails only for messages that are not valid protos (e.g. Any without a
  // resolvable type), which the API has none of.
  assert(status.ok());
  (void)status;
  return nlohmann::ordered_json::parse(json);
}

}  // namespace

Table::Table(std::vector<std::string> headers) : headers_(std::move(headers)) {}

void Table::AddRow(std::vector<std::string> cells) {
  assert(cells.size() == headers_.size());
  rows_.push_back(std::move(cells));
}

void Table::Print(std::ostream& out) const {
  std::vector<size_t> widths(headers_.size());
  for (size_t c = 0; c < headers_.size(); ++c) widths[c] = headers_[c].size();
  for (const auto& row : rows_) {
    for (size_t c = 0; c < row.size(); ++c) widths[c] = std::max(widths[c], row[c].size());
  }
  auto print_row = [&](const std::vector<std::string>& row) {
    std::string line;
    for (size_t c = 0; c < row.size(); ++c) {
      line += row[c];
      if (c + 1 < row.size()) line += std::string(widths[c] - row[c].size(), ' ') + kColumnGap;
    }
    // Empty trailing cells would otherwise leave padding at the line end.
    line.erase(line.find_last_not_of(' ') + 1);
    out << line << '\n';
  };
  print_row(headers_);
  for (const auto& row : rows_) print_row(row);
}

void Details::Add(std::string key, std::string value) {
  fields_.emplace_back(std::move(key), std::move(value));
}

void Details::Print(std::ostream& out) const {
  size_t width = 0;
  for (const auto& [key, value] : fields_) width = std::max(width, key.size() + 1);
  for (const auto& [key, value] : fields_) {
    const std::string pad(width - key.size() - 1 + 2, ' ');
    const std::vector<absl::string_view> lines = absl::StrSplit(value, '\n');
    out << key << ':' << pad << lines[0] << '\n';
    const std::string indent(width + 2, ' ');
    for (size_t i = 1; i < lines.size(); ++i) out << indent << lines[i] << '\n';
  }
}

std::string ToJson(const google::protobuf::Message& message) {
  return ToJsonValue(message).dump(2);
}

std::string ToJsonLine(const google::protobuf::Message& message) {
  return ToJsonValue(message).dump();
}

std::string ToJsonItems(const std::vector<const google::protobuf::Message*>& items,
                        const std::string& next_page_token) {
  nlohmann::ordered_json list = nlohmann::ordered_json::array();
  for (const auto* item : items) list.push_back(ToJsonValue(*item));
  nlohmann::ordered_json doc;
  doc["items"] = std::move(list);
  if (!next_page_token.empty()) doc["nextPageToken"] = next_page_token;
  return doc.dump(2);
}

std::string FormatTimestamp(const google::protobuf::Timestamp& t) {
  if (t.seconds() == 0 && t.nanos() == 0) return "";
  const absl::Time time = absl::FromUnixSeconds(t.seconds());
  return absl::FormatTime("%Y-%m-%dT%H:%M:%SZ", time, absl::UTCTimeZone());
}

std::string FormatAge(const google::protobuf::Timestamp& t) {
  if (t.seconds() == 0 && t.nanos() == 0) return "<unknown>";
  const int64_t seconds = std::max<int64_t>(0, absl::ToUnixSeconds(absl::Now()) - t.seconds());
  constexpr int64_t kMinute = 60;
  constexpr int64_t kHour = 60 * kMinute;
  constexpr int64_t kDay = 24 * kHour;
  // Like kubectl: a unit is used once there are two of it.
  if (seconds < 2 * kMinute) return absl::StrCat(seconds, "s");
  if (seconds < 2 * kHour) return absl::StrCat(seconds / kMinute, "m");
  if (seconds < 2 * kDay) return absl::StrCat(seconds / kHour, "h");
  return absl::StrCat(seconds / kDay, "d");
}

std::string FormatGain(double gain) { return absl::StrFormat("%.4f", gain); }

}  // namespace prclient
