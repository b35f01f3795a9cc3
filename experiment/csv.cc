#include "experiment/csv.h"

#include "absl/strings/str_cat.h"
#include "absl/strings/str_replace.h"

namespace policy_reuse {

std::string CsvField(absl::string_view field) {
  if (field.find_first_of(",\"\r\n") == absl::string_view::npos) return std::string(field);
  return absl::StrCat("\"", absl::StrReplaceAll(field, {{"\"", "\"\""}}), "\"");
}

std::string FigureToCsv(const Figure& figure) {
  std::string csv = "panel,method,x,mean,stddev\n";
  for (const Panel& panel : figure.panels) {
    const std::string panel_field = CsvField(panel.id);
    for (const Series& s : panel.series) {
      const std::string method_field = CsvField(s.name);
      for (size_t i = 0; i < s.x.size(); ++i) {
        // StrCat prints doubles with six significant digits, plenty for a
        // gain averaged over ten runs and short enough to keep files small.
        absl::StrAppend(&csv, panel_field, ",", method_field, ",", s.x[i], ",", s.mean[i], ",",
                        s.stddev[i], "\n");
      }
    }
  }
  return csv;
}

}  // namespace policy_reuse
