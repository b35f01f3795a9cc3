// Line plots of a figure panel as standalone SVG documents.
//
// Hand-written SVG keeps the project free of a plotting dependency and the
// output diffable. Each series is a polyline in its own colour; error bars
// (one standard deviation over runs) are drawn only at the panel's sparse
// error-bar points and nudged sideways per series so that overlapping bars
// of different methods stay readable. The legend sits right of the plot,
// where it never covers a curve.
#ifndef POLICY_REUSE_EXPERIMENT_SVG_PLOT_H_
#define POLICY_REUSE_EXPERIMENT_SVG_PLOT_H_

#include <string>
#include <vector>

#include "absl/strings/string_view.h"
#include "experiment/figure.h"
#include "experiment/svg_xml.h"  // XmlEscape, which it uses and offers.

namespace policy_reuse {

// An axis range with round tick marks: min, min + step, ..., max.
struct AxisTicks {
  double min = 0;
  double max = 1;
  double step = 0.2;
  int decimals = 1;  // Enough to print every tick exactly.

  std::vector<double> Values() const;
};

// Ticks covering [lo, hi] with about `target` intervals of 1, 2, 2.5 or 5
// times a power of ten. An empty range is widened to a unit one.
AxisTicks NiceTicks(double lo, double hi, int target = 5);

// The panel as an SVG document, its title above the plot.
std::string RenderPanelSvg(const Panel& panel);

}  // namespace policy_reuse

#endif  // POLICY_REUSE_EXPERIMENT_SVG_PLOT_H_
