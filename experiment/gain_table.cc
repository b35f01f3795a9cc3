#include "experiment/gain_table.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"

namespace policy_reuse {
namespace {

// Display width of UTF-8 text: one column per code point, which holds for
// the Greek letters and symbols used in method names.
size_t Columns(const std::string& s) {
  return std::count_if(s.begin(), s.end(), [](char c) { return (c & 0xC0) != 0x80; });
}

std::string Pad(const std::string& s, size_t width) {
  return s + std::string(width - std::min(width, Columns(s)), ' ');
}

}  // namespace

std::vector<int> GainTableCheckpoints(int trials) {
  std::vector<int> checkpoints;
  for (const int n : kGainTableCheckpoints) {
    if (n <= trials) checkpoints.push_back(n);
  }
  return checkpoints;
}

GainTable MakeGainTable(const std::vector<const MethodResult*>& results,
                        const std::vector<int>& checkpoints) {
  GainTable table;
  table.checkpoints = checkpoints;
  for (const MethodResult* r : results) {
    GainTable::Row row;
    row.method = r->name;
    for (const int n : checkpoints) {
      const size_t i = static_cast<size_t>(n) - 1;
      const bool have = i < r->learning.mean.size();
      row.mean.push_back(have ? r->learning.mean[i] : std::numeric_limits<double>::quiet_NaN());
      row.stddev.push_back(have ? r->learning.stddev[i] : std::numeric_limits<double>::quiet_NaN());
    }
    table.rows.push_back(std::move(row));
  }
  return table;
}

std::string FormatGainTable(const GainTable& table) {
  std::vector<std::vector<std::string>> cells;
  std::vector<std::string> header = {"strategy"};
  for (const int n : table.checkpoints) header.push_back(absl::StrCat("N = ", n));
  cells.push_back(std::move(header));
  for (const GainTable::Row& row : table.rows) {
    std::vector<std::string> line = {row.method};
    for (size_t c = 0; c < row.mean.size(); ++c) {
      line.push_back(std::isnan(row.mean[c])
                         ? std::string("–")
                         : absl::StrFormat("%.2f ± %.2f", row.mean[c], row.stddev[c]));
    }
    cells.push_back(std::move(line));
  }
  std::vector<size_t> widths(cells.front().size(), 3);
  for (const auto& line : cells) {
    for (size_t c = 0; c < line.size(); ++c) widths[c] = std::max(widths[c], Columns(line[c]));
  }
  std::string out;
  for (size_t r = 0; r < cells.size(); ++r) {
    out += "|";
    for (size_t c = 0; c < widths.size(); ++c)
      absl::StrAppend(&out, " ", Pad(cells[r][c], widths[c]), " |");
    out += "\n";
    if (r == 0) {
      out += "|";
      for (const size_t w : widths) absl::StrAppend(&out, std::string(w + 2, '-'), "|");
      out += "\n";
    }
  }
  return out;
}

}  // namespace policy_reuse
