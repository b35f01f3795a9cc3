// Generic printing: aligned tables and key/value details for people,
// protobuf JSON for scripts. What goes in the rows is describe.h's business.
#ifndef POLICY_REUSE_CLIENT_OUTPUT_H_
#define POLICY_REUSE_CLIENT_OUTPUT_H_

#include <google/protobuf/message.h>
#include <google/protobuf/timestamp.pb.h>

#include <ostream>
#include <string>
#include <utility>
#include <vector>

namespace prclient {

// Columns left-aligned and three spaces apart, as kubectl prints them; the
// last column is not padded so that lines carry no trailing blanks.
class Table {
 public:
  explicit Table(std::vector<std::string> headers);

  // A row must have as many cells as there are headers.
  void AddRow(std::vector<std::string> cells);
  bool empty() const { return rows_.empty(); }

  void Print(std::ostream& out) const;

 private:
  std::vector<std::string> headers_;
  std::vector<std::vector<std::string>> rows_;
};

// "Key:   value" lines with the values aligned. A value with newlines
// continues on indented lines.
class Details {
 public:
  void Add(std::string key, std::string value);
  void Print(std::ostream& out) const;

 private:
  std::vector<std::pair<std::string, std::string>> fields_;
};

// Protobuf JSON (lowerCamelCase names, enums by name, 64-bit integers as
// strings), with fields at their default value printed too, so scripts
// find every key, and indented two spaces.
std::string ToJson(const google::protobuf::Message& message);
// The same on a single line, for one-event-per-line streams.
std::string ToJsonLine(const google::protobuf::Message& message);
// {"items": [...]}, the shape of every list command's output, with
// "nextPageToken" added when the listing stopped before the last page.
std::string ToJsonItems(const std::vector<const google::protobuf::Message*>& items,
                        const std::string& next_page_token);

// Display forms of common values.
std::string FormatTimestamp(const google::protobuf::Timestamp& t);  // RFC 3339, UTC; "" if unset.
std::string FormatAge(const google::protobuf::Timestamp& t);        // "42s", "5m", "3h", "2d".
std::string FormatGain(double gain);                                // Four decimals.

}  // namespace prclient

#endif  // POLICY_REUSE_CLIENT_OUTPUT_H_
