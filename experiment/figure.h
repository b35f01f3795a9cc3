// The data of one reproduced figure of the paper, independent of how it is
// written out: a figure has panels (the paper's "(a)", "(b)"), a panel has
// series (one curve per method), a series has one (x, mean, stddev) point
// per trial or test. The CSV and SVG writers both read this, so the two
// outputs of a figure can never disagree.
#ifndef POLICY_REUSE_EXPERIMENT_FIGURE_H_
#define POLICY_REUSE_EXPERIMENT_FIGURE_H_

#include <string>
#include <vector>

namespace policy_reuse {

struct Series {
  std::string name;  // Legend label and CSV "method" column.
  std::vector<double> x;
  std::vector<double> mean;
  std::vector<double> stddev;  // Over runs; all zero for exact curves (Figure 1).
};

struct Panel {
  std::string id;  // "a", "b", ...; the CSV "panel" column and the SVG file suffix.
  std::string title;
  std::string x_label;
  std::string y_label;
  std::vector<Series> series;
  // Error bars are drawn only where x is a multiple of this (0: at every
  // point), because a bar at each of 2000 trials would hide the curves.
  double error_bar_every = 0;
  bool show_error_bars = true;
  // Panels that carry extra data for the CSV only (e.g. test steps next to
  // the test gain of the paper's test curves) get no SVG.
  bool plotted = true;
};

struct Figure {
  int number = 0;
  std::string title;
  std::vector<Panel> panels;
  // Findings that are not curves, e.g. which candidate Policy Reuse chose
  // in each run; printed and written to the summary.
  std::vector<std::string> notes;
};

}  // namespace policy_reuse

#endif  // POLICY_REUSE_EXPERIMENT_FIGURE_H_
