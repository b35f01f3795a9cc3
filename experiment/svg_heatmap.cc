#include "experiment/svg_heatmap.h"

#include <algorithm>
#include <cmath>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "experiment/svg_xml.h"

namespace policy_reuse {
namespace {

constexpr double kCell = 76;
constexpr double kCharWidth = 7.2;  // Average glyph width at 12 px.
constexpr double kTitleHeight = 36;
constexpr double kScaleWidth = 16;

// The colour of t in [0, 1]: from near white to a dark blue, through
// linear steps in RGB that stay distinct in print.
std::string Colour(double t) {
  t = std::clamp(t, 0.0, 1.0);
  const double lo[3] = {247, 251, 255};
  const double hi[3] = {8, 48, 107};
  int c[3];
  for (int k = 0; k < 3; ++k) c[k] = static_cast<int>(std::lround(lo[k] + (hi[k] - lo[k]) * t));
  return absl::StrFormat("#%02x%02x%02x", c[0], c[1], c[2]);
}

double TextWidth(const std::string& s) { return kCharWidth * static_cast<double>(s.size()); }

}  // namespace

std::string RenderHeatmapSvg(const Heatmap& h) {
  const size_t rows = h.row_labels.size();
  const size_t columns = h.column_labels.size();
  if (h.values.size() != rows * columns ||
      (!h.errors.empty() && h.errors.size() != h.values.size())) {
    return "";
  }
  double lo = 0, hi = 0;
  for (const double v : h.values) {
    if (std::isfinite(v)) lo = std::min(lo, v), hi = std::max(hi, v);
  }
  if (hi <= lo) hi = lo + 1;
  double label_width = TextWidth(h.row_axis);
  for (const std::string& l : h.row_labels) label_width = std::max(label_width, TextWidth(l));
  double column_label_height = 0;
  for (const std::string& l : h.column_labels) {
    column_label_height = std::max(column_label_height, TextWidth(l));
  }
  // Column labels are written at 45 degrees above their cells.
  const double left = 16 + label_width + 10;
  const double top = kTitleHeight + 22 + column_label_height * 0.72 + 8;
  const double grid_w = kCell * columns;
  const double grid_h = kCell * rows;
  const double width = left + grid_w + 24 + kScaleWidth + 60;
  const double height = top + grid_h + 30;

  std::string svg = absl::StrFormat(
      "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"%.0f\" height=\"%.0f\" viewBox=\"0 0 "
      "%.0f %.0f\" font-family=\"sans-serif\">\n<rect width=\"100%%\" height=\"100%%\" "
      "fill=\"#fff\"/>\n",
      width, height, width, height);
  absl::StrAppend(&svg, "<text x=\"16\" y=\"24\" font-size=\"16\" font-weight=\"bold\">",
                  XmlEscape(h.title), "</text>\n");
  absl::StrAppendFormat(&svg,
                        "<text x=\"%.1f\" y=\"%.1f\" font-size=\"12\" fill=\"#555\">%s</text>\n",
                        left, kTitleHeight + 12, XmlEscape(h.column_axis + " →"));
  absl::StrAppendFormat(&svg,
                        "<text x=\"16\" y=\"%.1f\" font-size=\"12\" fill=\"#555\">%s</text>\n",
                        top - 8, XmlEscape(h.row_axis + " ↓"));
  for (size_t j = 0; j < columns; ++j) {
    const double x = left + kCell * (j + 0.5);
    absl::StrAppendFormat(&svg,
                          "<text x=\"%.1f\" y=\"%.1f\" font-size=\"12\" "
                          "transform=\"rotate(-45 %.1f %.1f)\">%s</text>\n",
                          x, top - 6, x, top - 6, XmlEscape(h.column_labels[j]));
  }
  for (size_t i = 0; i < rows; ++i) {
    const double y = top + kCell * (i + 0.5);
    absl::StrAppendFormat(&svg,
                          "<text x=\"%.1f\" y=\"%.1f\" font-size=\"12\" text-anchor=\"end\" "
                          "dominant-baseline=\"middle\">%s</text>\n",
                          left - 10, y, XmlEscape(h.row_labels[i]));
    for (size_t j = 0; j < columns; ++j) {
      const double v = h.values[i * columns + j];
      const double t = (v - lo) / (hi - lo);
      const double x = left + kCell * j;
      const double y0 = top + kCell * i;
      const std::string ink = t > 0.55 ? "#fff" : "#111";
      absl::StrAppendFormat(&svg,
                            "<rect x=\"%.1f\" y=\"%.1f\" width=\"%.1f\" height=\"%.1f\" "
                            "fill=\"%s\" stroke=\"#fff\"><title>%s, %s: %.*f</title></rect>\n",
                            x, y0, kCell, kCell, Colour(t), XmlEscape(h.row_labels[i]),
                            XmlEscape(h.column_labels[j]), h.decimals, v);
      const double ty = h.errors.empty() ? y0 + kCell / 2 : y0 + kCell / 2 - 6;
      absl::StrAppendFormat(&svg,
                            "<text x=\"%.1f\" y=\"%.1f\" font-size=\"14\" text-anchor=\"middle\" "
                            "dominant-baseline=\"middle\" fill=\"%s\">%.*f</text>\n",
                            x + kCell / 2, ty, ink, h.decimals, v);
      if (!h.errors.empty()) {
        absl::StrAppendFormat(&svg,
                              "<text x=\"%.1f\" y=\"%.1f\" font-size=\"11\" "
                              "text-anchor=\"middle\" dominant-baseline=\"middle\" "
                              "fill=\"%s\">± %.*f</text>\n",
                              x + kCell / 2, ty + 16, ink, h.decimals, h.errors[i * columns + j]);
      }
    }
  }
  // The colour scale: 20 steps from hi (top) to lo.
  const double sx = left + grid_w + 24;
  constexpr int kSteps = 20;
  for (int s = 0; s < kSteps; ++s) {
    absl::StrAppendFormat(&svg,
                          "<rect x=\"%.1f\" y=\"%.1f\" width=\"%.1f\" height=\"%.2f\" "
                          "fill=\"%s\"/>\n",
                          sx, top + grid_h * s / kSteps, kScaleWidth, grid_h / kSteps + 0.5,
                          Colour(1.0 - (s + 0.5) / kSteps));
  }
  absl::StrAppendFormat(&svg,
                        "<rect x=\"%.1f\" y=\"%.1f\" width=\"%.1f\" height=\"%.1f\" fill=\"none\" "
                        "stroke=\"#999\"/>\n",
                        sx, top, kScaleWidth, grid_h);
  for (const auto& [value, y] : {std::pair{hi, top + 4}, std::pair{lo, top + grid_h - 4}}) {
    absl::StrAppendFormat(&svg,
                          "<text x=\"%.1f\" y=\"%.1f\" font-size=\"11\" "
                          "dominant-baseline=\"middle\">%.*f</text>\n",
                          sx + kScaleWidth + 4, y, h.decimals, value);
  }
  svg += "</svg>\n";
  return svg;
}

}  // namespace policy_reuse
