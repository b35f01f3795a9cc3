#include "common/statistics.h"

#include <cmath>

namespace policy_reuse {

Band MeanAndStddev(const std::vector<std::vector<double>>& runs) {
  Band band;
  if (runs.empty()) return band;
  const size_t points = runs.front().size();
  const double n = static_cast<double>(runs.size());
  band.mean.assign(points, 0.0);
  band.stddev.assign(points, 0.0);
  for (const auto& run : runs) {
    for (size_t i = 0; i < points; ++i) band.mean[i] += run[i];
  }
  for (double& m : band.mean) m /= n;
  if (runs.size() < 2) return band;
  for (const auto& run : runs) {
    for (size_t i = 0; i < points; ++i) {
      const double d = run[i] - band.mean[i];
      band.stddev[i] += d * d;
    }
  }
  for (double& s : band.stddev) s = std::sqrt(s / (n - 1));
  return band;
}

}  // namespace policy_reuse
