// Percentiles and a plain-text table for the end-to-end benchmark's report.
#ifndef POLICY_REUSE_BENCH_SERVICE_BENCH_REPORT_H_
#define POLICY_REUSE_BENCH_SERVICE_BENCH_REPORT_H_

#include <string>
#include <vector>

namespace policy_reuse::bench {

// The q-quantile (0 <= q <= 1) by the nearest-rank method; sorts `values`.
// 0 when empty.
double Percentile(std::vector<double>& values, double q);
double Mean(const std::vector<double>& values);

// A table printed as Markdown, so it can go into docs/performance.md as is.
class Table {
 public:
  explicit Table(std::vector<std::string> header) : header_(std::move(header)) {}
  void AddRow(std::vector<std::string> row) { rows_.push_back(std::move(row)); }
  std::string ToString() const;

 private:
  std::vector<std::string> header_;
  std::vector<std::vector<std::string>> rows_;
};

// "%.*f".
std::string Fixed(double value, int decimals);
// Rounded, with thousands separated by commas: "1,234,567".
std::string Count(double value);

}  // namespace policy_reuse::bench

#endif  // POLICY_REUSE_BENCH_SERVICE_BENCH_REPORT_H_
