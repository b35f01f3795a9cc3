#include "common/softmax.h"

#include <algorithm>
#include <cmath>

namespace policy_reuse {

void SoftmaxProbabilities(std::span<const double> w, double tau, std::vector<double>& out) {
  out.resize(w.size());
  if (w.empty()) return;
  double top = tau * w[0];
  for (const double x : w) top = std::max(top, tau * x);
  double total = 0;
  for (size_t j = 0; j < w.size(); ++j) {
    out[j] = std::exp(tau * w[j] - top);
    total += out[j];
  }
  for (double& p : out) p /= total;
}

int DrawIndex(std::span<const double> probabilities, Rng& rng) {
  double u = UniformUnit(rng);
  int last = 0;
  for (size_t j = 0; j < probabilities.size(); ++j) {
    if (probabilities[j] <= 0) continue;
    last = static_cast<int>(j);
    if (u < probabilities[j]) return last;
    u -= probabilities[j];
  }
  return last;
}

}  // namespace policy_reuse
