// Mean and standard deviation across the runs of an experiment.
#ifndef POLICY_REUSE_COMMON_STATISTICS_H_
#define POLICY_REUSE_COMMON_STATISTICS_H_

#include <vector>

namespace policy_reuse {

// One curve with its spread: mean[i] and stddev[i] over runs at point i.
struct Band {
  std::vector<double> mean;
  std::vector<double> stddev;  // Sample standard deviation (n - 1); 0 for one run.
};

// `runs[r][i]` is run r's value at point i; all runs have the same length.
Band MeanAndStddev(const std::vector<std::vector<double>>& runs);

}  // namespace policy_reuse

#endif  // POLICY_REUSE_COMMON_STATISTICS_H_
