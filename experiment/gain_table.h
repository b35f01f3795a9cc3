// The running average gain after the first N trials, per method: the
// numbers that the reference table in docs of the office domain
// (shared/domains/README.md) reports, so a reproduction can be checked
// against it at a glance.
#ifndef POLICY_REUSE_EXPERIMENT_GAIN_TABLE_H_
#define POLICY_REUSE_EXPERIMENT_GAIN_TABLE_H_

#include <string>
#include <vector>

#include "common/experiment.h"

namespace policy_reuse {

// The reference table's columns.
inline constexpr int kGainTableCheckpoints[] = {25, 100, 400, 2000};

struct GainTable {
  std::vector<int> checkpoints;  // N, ascending.
  struct Row {
    std::string method;
    // Running average gain over the first N trials, mean and standard
    // deviation over runs; NaN where the method ran fewer than N trials.
    std::vector<double> mean;
    std::vector<double> stddev;
  };
  std::vector<Row> rows;
};

// The kGainTableCheckpoints that do not exceed `trials`.
std::vector<int> GainTableCheckpoints(int trials);

GainTable MakeGainTable(const std::vector<const MethodResult*>& results,
                        const std::vector<int>& checkpoints);

// A Markdown table laid out like the reference one ("| strategy | N = 25 |
// ..." with "0.02 ± 0.02" cells), columns padded so that it also reads well
// on a terminal.
std::string FormatGainTable(const GainTable& table);

}  // namespace policy_reuse

#endif  // POLICY_REUSE_EXPERIMENT_GAIN_TABLE_H_
