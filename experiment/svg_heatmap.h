// A matrix of numbers as a standalone SVG heatmap: one square cell per
// entry, coloured on a white-to-blue scale from the smallest entry (or 0,
// whichever is lower) to the largest, with its value (and, when given, its
// standard deviation) printed in it, row labels on the left, column labels
// above, and the colour scale on the right. For the similarity matrix
// (prclient similarity show --svg) and any other small matrix; in pr_svg.
//
// Thread safety: a pure function.
#ifndef POLICY_REUSE_EXPERIMENT_SVG_HEATMAP_H_
#define POLICY_REUSE_EXPERIMENT_SVG_HEATMAP_H_

#include <string>
#include <vector>

namespace policy_reuse {

struct Heatmap {
  std::string title;
  std::string row_axis;     // What the rows are, e.g. "policy reused".
  std::string column_axis;  // What the columns are, e.g. "task".
  std::vector<std::string> row_labels;
  std::vector<std::string> column_labels;
  // rows x columns, row-major; `errors`, empty or of the same size, is
  // printed as "± e" under each value.
  std::vector<double> values;
  std::vector<double> errors;
  int decimals = 3;
};

// Empty when values does not have rows x columns entries, or errors is
// neither empty nor of that size.
std::string RenderHeatmapSvg(const Heatmap& heatmap);

}  // namespace policy_reuse

#endif  // POLICY_REUSE_EXPERIMENT_SVG_HEATMAP_H_
