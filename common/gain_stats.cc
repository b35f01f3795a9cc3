#include "common/gain_stats.h"

#include <algorithm>
#include <cmath>

namespace policy_reuse {

double StudentT975(int dof) {
  static constexpr double kTable[] = {12.706205, 4.302653, 3.182446, 2.776445, 2.570582, 2.446912,
                                      2.364624,  2.306004, 2.262157, 2.228139, 2.200985, 2.178813,
                                      2.160369,  2.144787, 2.131450, 2.119905, 2.109816, 2.100922,
                                      2.093024,  2.085963, 2.079614, 2.073873, 2.068658, 2.063899,
                                      2.059539,  2.055529, 2.051831, 2.048407, 2.045230, 2.042272};
  if (dof < 1) dof = 1;
  if (dof <= 30) return kTable[dof - 1];
  constexpr double z = 1.959963984540054;
  if (dof >= 1'000'000) return z;
  // Cornish-Fisher expansion of t in powers of 1/dof (Abramowitz & Stegun
  // 26.7.5), to the fourth term.
  const double v = dof;
  const double z2 = z * z;
  const double g1 = (z2 + 1) * z / 4;
  const double g2 = ((5 * z2 + 16) * z2 + 3) * z / 96;
  const double g3 = (((3 * z2 + 19) * z2 + 17) * z2 - 15) * z / 384;
  return z + g1 / v + g2 / (v * v) + g3 / (v * v * v);
}

double GainStats::stddev() const {
  if (count_ < 2) return 0.0;
  const double n = count_;
  const double variance = (sum_squares_ - sum_ * sum_ / n) / (n - 1);
  return variance > 0 ? std::sqrt(variance) : 0.0;
}

Interval GainStats::Interval95() const {
  if (count_ < 2) return {0.0, 1.0};
  const double half = StudentT975(count_ - 1) * stddev() / std::sqrt(static_cast<double>(count_));
  const double m = mean();
  return {std::clamp(m - half, 0.0, 1.0), std::clamp(m + half, 0.0, 1.0)};
}

}  // namespace policy_reuse
