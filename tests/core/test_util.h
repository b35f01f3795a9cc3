// Helpers shared by the core tests: frequency checks and small maps.
#ifndef POLICY_REUSE_TESTS_CORE_TEST_UTIL_H_
#define POLICY_REUSE_TESTS_CORE_TEST_UTIL_H_

#include <cmath>
#include <string>
#include <vector>

#include "common/grid_map.h"
#include "gtest/gtest.h"

namespace policy_reuse::testing {

// Pearson's chi-square statistic of `counts` against `probabilities`
// (which sum to 1). Cells with expected count 0 must have count 0.
inline double ChiSquare(const std::vector<long>& counts, const std::vector<double>& probabilities) {
  long total = 0;
  for (long c : counts) total += c;
  double chi2 = 0;
  for (size_t i = 0; i < counts.size(); ++i) {
    const double expected = probabilities[i] * static_cast<double>(total);
    if (expected == 0) {
      EXPECT_EQ(counts[i], 0) << "outcome " << i << " has probability 0";
      continue;
    }
    const double d = static_cast<double>(counts[i]) - expected;
    chi2 += d * d / expected;
  }
  return chi2;
}

// The chi-square value exceeded with probability about 0.001 for `dof`
// degrees of freedom (Wilson-Hilferty approximation; good to a few percent
// even for dof = 1, which is plenty for a pass/fail threshold).
inline double ChiSquareCritical(int dof) {
  const double z = 3.09;  // Upper 0.001 quantile of the standard normal.
  const double k = dof;
  const double c = 1.0 - 2.0 / (9.0 * k) + z * std::sqrt(2.0 / (9.0 * k));
  return k * c * c * c;
}

// Number of outcomes with non-zero probability, minus one.
inline int DegreesOfFreedom(const std::vector<double>& probabilities) {
  int n = 0;
  for (double p : probabilities) n += p > 0 ? 1 : 0;
  return n - 1;
}

inline GridMap ParseOrDie(const std::string& text) {
  auto map = GridMap::Parse(text);
  EXPECT_TRUE(map.ok()) << map.status();
  return *std::move(map);
}

// A one-row corridor of `free` cells: cells (1, 1) .. (free, 1).
inline GridMap Corridor(int free) {
  const std::string wall(free + 2, '#');
  return ParseOrDie(wall + "\n#" + std::string(free, '.') + "#\n" + wall + "\n");
}

}  // namespace policy_reuse::testing

#endif  // POLICY_REUSE_TESTS_CORE_TEST_UTIL_H_
