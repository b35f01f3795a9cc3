#include "experiment/svg_plot.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"

namespace policy_reuse {
namespace {

// Page layout in pixels. The legend to the right of the plot area makes the
// page as much wider as its longest label needs.
constexpr double kPlotWidth = 560;
constexpr double kPlotHeight = 380;
constexpr double kLeft = 78;
constexpr double kTop = 48;
constexpr double kBottom = 62;
constexpr double kHeight = kTop + kPlotHeight + kBottom;
constexpr double kLegendGap = 18;
constexpr double kLegendSample = 26;      // Length of the line sample.
constexpr double kLegendCharWidth = 7.6;  // Average glyph width at 13 px.

// The clip region reaches this far left and right of the frame, so that the
// nudged error bars at the last trial are not cut in half. Vertically it
// stays at the frame: that is where out-of-range bar ends must stop.
constexpr double kClipSlack = 10;

// Series with at most this many points (test curves) also get a marker at
// each point, since they are discrete measurements.
constexpr size_t kMaxMarkedPoints = 60;

// Tableau 10: distinct hues that stay apart for colour-blind readers too.
constexpr const char* kColours[] = {"#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd",
                                    "#8c564b", "#e377c2", "#7f7f7f", "#bcbd22", "#17becf"};
constexpr int kNumColours = sizeof(kColours) / sizeof(kColours[0]);

constexpr const char* kFont = "font-family=\"DejaVu Sans, Helvetica, Arial, sans-serif\"";

std::string Px(double v) { return absl::StrFormat("%.1f", v); }

int DecimalsFor(double step) {
  for (int d = 0; d < 8; ++d) {
    const double scaled = step * std::pow(10.0, d);
    if (std::abs(scaled - std::round(scaled)) < 1e-6 * std::max(1.0, scaled)) return d;
  }
  return 8;
}

// Display width of UTF-8 text in characters (code points).
size_t Characters(absl::string_view s) {
  return std::count_if(s.begin(), s.end(), [](char c) { return (c & 0xC0) != 0x80; });
}

bool OnErrorBarGrid(double x, double every) {
  if (every <= 0) return true;
  const double r = std::fmod(x, every);
  return std::min(r, every - r) < 1e-9 * std::max(1.0, every);
}

struct Extent {
  double x_lo = std::numeric_limits<double>::infinity();
  double x_hi = -std::numeric_limits<double>::infinity();
  double y_lo = 0;  // Gains and probabilities start at 0; keep the origin in view.
  double y_hi = -std::numeric_limits<double>::infinity();
};

Extent DataExtent(const Panel& panel) {
  Extent e;
  for (const Series& s : panel.series) {
    for (size_t i = 0; i < s.x.size(); ++i) {
      e.x_lo = std::min(e.x_lo, s.x[i]);
      e.x_hi = std::max(e.x_hi, s.x[i]);
      // The lower end follows the means only: a mean minus a standard
      // deviation below zero is not a value a gain can take, so those bar
      // ends are clipped rather than stretching the axis.
      e.y_lo = std::min(e.y_lo, s.mean[i]);
      const bool bar = panel.show_error_bars && OnErrorBarGrid(s.x[i], panel.error_bar_every);
      e.y_hi = std::max(e.y_hi, s.mean[i] + (bar ? s.stddev[i] : 0.0));
    }
  }
  if (!std::isfinite(e.x_lo)) e = Extent{0, 1, 0, 1};
  // Counting axes (trials, steps) start at 0 like the paper's.
  e.x_lo = std::min(e.x_lo, 0.0);
  return e;
}

}  // namespace

std::vector<double> AxisTicks::Values() const {
  std::vector<double> values;
  const int n = static_cast<int>(std::round((max - min) / step));
  for (int i = 0; i <= n; ++i) values.push_back(min + step * i);
  return values;
}

AxisTicks NiceTicks(double lo, double hi, int target) {
  if (!(hi > lo)) hi = lo + 1;
  target = std::max(1, target);
  const double magnitude = std::pow(10.0, std::floor(std::log10((hi - lo) / target)));
  // Of the round steps near the raw one, take the one whose interval count
  // is closest to the target (the larger step on a tie): "0 to 0.3 by 0.05"
  // reads better than "by 0.1" with only three intervals.
  AxisTicks best;
  int best_miss = std::numeric_limits<int>::max();
  for (const double scale : {0.1, 1.0, 10.0}) {
    for (const double m : {1.0, 2.0, 2.5, 5.0}) {
      const double step = m * scale * magnitude;
      const double min = std::floor(lo / step + 1e-9) * step;
      const double max = std::ceil(hi / step - 1e-9) * step;
      const int miss = std::abs(static_cast<int>(std::round((max - min) / step)) - target);
      if (miss <= best_miss) {
        best_miss = miss;
        best = AxisTicks{min, max, step, DecimalsFor(step)};
      }
    }
  }
  return best;
}

std::string RenderPanelSvg(const Panel& panel) {
  const Extent extent = DataExtent(panel);
  const AxisTicks xt = NiceTicks(extent.x_lo, extent.x_hi);
  const AxisTicks yt = NiceTicks(extent.y_lo, extent.y_hi);
  const auto px = [&](double x) { return kLeft + (x - xt.min) / (xt.max - xt.min) * kPlotWidth; };
  const auto py = [&](double y) {
    return kTop + kPlotHeight - (y - yt.min) / (yt.max - yt.min) * kPlotHeight;
  };

  size_t longest = 0;
  for (const Series& s : panel.series) longest = std::max(longest, Characters(s.name));
  const double width = std::ceil(kLeft + kPlotWidth + kLegendGap + kLegendSample + 8 +
                                 kLegendCharWidth * static_cast<double>(longest) + 16);

  std::string svg = absl::StrCat(
      "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n",
      "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"", width, "\" height=\"", kHeight,
      "\" viewBox=\"0 0 ", width, " ", kHeight, "\">\n",
      "<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n", "<clipPath id=\"plot\"><rect x=\"",
      Px(kLeft - kClipSlack), "\" y=\"", Px(kTop), "\" width=\"", Px(kPlotWidth + 2 * kClipSlack),
      "\" height=\"", Px(kPlotHeight), "\"/></clipPath>\n");

  // Title.
  absl::StrAppend(&svg, "<text x=\"", Px(kLeft + kPlotWidth / 2), "\" y=\"", Px(kTop - 18),
                  "\" text-anchor=\"middle\" font-size=\"16\" font-weight=\"bold\" ", kFont, ">",
                  XmlEscape(panel.title), "</text>\n");

  // Grid lines and ticks.
  absl::StrAppend(&svg, "<g ", kFont, " font-size=\"12\" fill=\"#333\">\n");
  for (const double y : yt.Values()) {
    const std::string yy = Px(py(y));
    absl::StrAppend(&svg, "<line x1=\"", Px(kLeft), "\" y1=\"", yy, "\" x2=\"",
                    Px(kLeft + kPlotWidth), "\" y2=\"", yy, "\" stroke=\"#e5e5e5\"/>\n",
                    "<line x1=\"", Px(kLeft - 5), "\" y1=\"", yy, "\" x2=\"", Px(kLeft), "\" y2=\"",
                    yy, "\" stroke=\"#333\"/>\n", "<text x=\"", Px(kLeft - 8), "\" y=\"",
                    Px(py(y) + 4), "\" text-anchor=\"end\">",
                    absl::StrFormat("%.*f", yt.decimals, y), "</text>\n");
  }
  for (const double x : xt.Values()) {
    const std::string xx = Px(px(x));
    absl::StrAppend(&svg, "<line x1=\"", xx, "\" y1=\"", Px(kTop + kPlotHeight), "\" x2=\"", xx,
                    "\" y2=\"", Px(kTop + kPlotHeight + 5), "\" stroke=\"#333\"/>\n", "<text x=\"",
                    xx, "\" y=\"", Px(kTop + kPlotHeight + 20), "\" text-anchor=\"middle\">",
                    absl::StrFormat("%.*f", xt.decimals, x), "</text>\n");
  }
  absl::StrAppend(&svg, "</g>\n");

  // Axis labels.
  absl::StrAppend(&svg, "<text x=\"", Px(kLeft + kPlotWidth / 2), "\" y=\"", Px(kHeight - 16),
                  "\" text-anchor=\"middle\" font-size=\"14\" ", kFont, ">",
                  XmlEscape(panel.x_label), "</text>\n");
  absl::StrAppend(&svg, "<text transform=\"translate(", Px(22), ",", Px(kTop + kPlotHeight / 2),
                  ") rotate(-90)\" text-anchor=\"middle\" font-size=\"14\" ", kFont, ">",
                  XmlEscape(panel.y_label), "</text>\n");

  // Curves and error bars, clipped to the plot area.
  const int n = static_cast<int>(panel.series.size());
  absl::StrAppend(&svg, "<g clip-path=\"url(#plot)\" fill=\"none\" stroke-width=\"1.6\">\n");
  for (int i = 0; i < n; ++i) {
    const Series& s = panel.series[i];
    const char* colour = kColours[i % kNumColours];
    absl::StrAppend(&svg, "<polyline stroke=\"", colour, "\" stroke-linejoin=\"round\" points=\"");
    for (size_t k = 0; k < s.x.size(); ++k) {
      absl::StrAppend(&svg, k ? " " : "", Px(px(s.x[k])), ",", Px(py(s.mean[k])));
    }
    absl::StrAppend(&svg, "\"/>\n");
    if (s.x.size() <= kMaxMarkedPoints) {
      for (size_t k = 0; k < s.x.size(); ++k) {
        absl::StrAppend(&svg, "<circle cx=\"", Px(px(s.x[k])), "\" cy=\"", Px(py(s.mean[k])),
                        "\" r=\"2.5\" fill=\"", colour, "\" stroke=\"none\"/>\n");
      }
    }
    if (!panel.show_error_bars) continue;
    // Spread the bars of different series a few pixels apart around the
    // true x so that they do not sit on top of each other.
    const double nudge = (i - (n - 1) / 2.0) * 3.0;
    absl::StrAppend(&svg, "<path stroke=\"", colour, "\" stroke-width=\"1.2\" d=\"");
    for (size_t k = 0; k < s.x.size(); ++k) {
      if (!OnErrorBarGrid(s.x[k], panel.error_bar_every) || !(s.stddev[k] > 0)) continue;
      const double x = px(s.x[k]) + nudge;
      const double y0 = py(s.mean[k] - s.stddev[k]);
      const double y1 = py(s.mean[k] + s.stddev[k]);
      absl::StrAppend(&svg, "M", Px(x), " ", Px(y0), "V", Px(y1), "M", Px(x - 3), " ", Px(y0),
                      "h6M", Px(x - 3), " ", Px(y1), "h6");
    }
    absl::StrAppend(&svg, "\"/>\n");
  }
  absl::StrAppend(&svg, "</g>\n");

  // Plot frame on top of the curves.
  absl::StrAppend(&svg, "<rect x=\"", Px(kLeft), "\" y=\"", Px(kTop), "\" width=\"", Px(kPlotWidth),
                  "\" height=\"", Px(kPlotHeight), "\" fill=\"none\" stroke=\"#333\"/>\n");

  // Legend.
  absl::StrAppend(&svg, "<g ", kFont, " font-size=\"13\">\n");
  for (int i = 0; i < n; ++i) {
    const double y = kTop + 14 + 22 * i;
    const double x = kLeft + kPlotWidth + kLegendGap;
    absl::StrAppend(&svg, "<line x1=\"", Px(x), "\" y1=\"", Px(y), "\" x2=\"",
                    Px(x + kLegendSample), "\" y2=\"", Px(y), "\" stroke=\"",
                    kColours[i % kNumColours], "\" stroke-width=\"2.5\"/>\n", "<text x=\"",
                    Px(x + kLegendSample + 8), "\" y=\"", Px(y + 4.5), "\">",
                    XmlEscape(panel.series[i].name), "</text>\n");
  }
  absl::StrAppend(&svg, "</g>\n</svg>\n");
  return svg;
}

}  // namespace policy_reuse
