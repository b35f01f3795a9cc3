// What every hand-written SVG document of the project shares: escaping
// text for XML. In pr_svg, a library with no dependency but Abseil, so that
// prclient's heatmap and prexperiment's plots use the one copy.
#ifndef POLICY_REUSE_EXPERIMENT_SVG_XML_H_
#define POLICY_REUSE_EXPERIMENT_SVG_XML_H_

#include <string>

#include "absl/strings/string_view.h"

namespace policy_reuse {

// `text` with the characters special to XML escaped.
std::string XmlEscape(absl::string_view text);

}  // namespace policy_reuse

#endif  // POLICY_REUSE_EXPERIMENT_SVG_XML_H_
