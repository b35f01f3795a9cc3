#include "client/similarity_view.h"

#include <sstream>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "client/names.h"
#include "client/output.h"
#include "experiment/svg_heatmap.h"

namespace prclient {

namespace pb = ::policyreuse::v1;

std::string FormatSimilarityTable(const pb::SimilarityMatrix& m) {
  const int n = m.policies_size();
  if (n == 0 || m.mean_size() != n * n || m.stddev_size() != n * n) return "(no matrix)\n";
  std::vector<std::string> headers = {"PI_i \\ OMEGA_j"};
  for (const std::string& p : m.policies()) headers.push_back(IdOf(p));
  Table table(headers);
  std::vector<int> best(n, 0);  // Row of each column's largest entry.
  for (int j = 0; j < n; ++j) {
    for (int i = 0; i < n; ++i) {
      if (m.mean(i * n + j) > m.mean(best[j] * n + j)) best[j] = i;
    }
  }
  for (int i = 0; i < n; ++i) {
    std::vector<std::string> row = {IdOf(m.policies(i))};
    for (int j = 0; j < n; ++j) {
      row.push_back(absl::StrFormat("%.3f ± %.3f%s", m.mean(i * n + j), m.stddev(i * n + j),
                                    best[j] == i ? "*" : " "));
    }
    table.AddRow(std::move(row));
  }
  std::ostringstream out;
  out << "W(Pi_i, Omega_j): mean gain of " << m.trials() << " trials of pi-reuse of Pi_i on task "
      << "Omega_j (the task of policy j), ± sd over " << m.runs()
      << " runs; * the largest of each column\n";
  table.Print(out);
  return out.str();
}

std::string RenderSimilaritySvg(const pb::SimilarityMatrix& m, const std::string& job) {
  policy_reuse::Heatmap h;
  h.title = absl::StrCat("Similarity matrix of ", job, ": W(Π_i, Ω_j), ", m.trials(), " trials, ",
                         m.runs(), " runs");
  h.row_axis = "Π_i (policy reused)";
  h.column_axis = "Ω_j (task of policy j)";
  for (const std::string& p : m.policies()) {
    h.row_labels.push_back(IdOf(p));
    h.column_labels.push_back(IdOf(p));
  }
  h.values.assign(m.mean().begin(), m.mean().end());
  h.errors.assign(m.stddev().begin(), m.stddev().end());
  return policy_reuse::RenderHeatmapSvg(h);
}

}  // namespace prclient
