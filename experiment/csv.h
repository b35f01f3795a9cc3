// A figure as CSV: one row per plotted point, so any plotting tool can
// redraw the paper's curves from the file alone.
//
// Columns: panel,method,x,mean,stddev. Rows are grouped by panel, then by
// series, in the figure's order. Fields holding a comma, quote or newline
// are quoted as in RFC 4180.
#ifndef POLICY_REUSE_EXPERIMENT_CSV_H_
#define POLICY_REUSE_EXPERIMENT_CSV_H_

#include <string>

#include "absl/strings/string_view.h"
#include "experiment/figure.h"

namespace policy_reuse {

// `field` quoted if it needs to be.
std::string CsvField(absl::string_view field);

// The whole figure, header line first, '\n' line ends.
std::string FigureToCsv(const Figure& figure);

}  // namespace policy_reuse

#endif  // POLICY_REUSE_EXPERIMENT_CSV_H_
