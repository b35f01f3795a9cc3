// The office domain's new task Omega and the paper's past policies Pi1..Pi4
// (learned to convergence once per test process), for the tests of the
// reuse methods.
#ifndef POLICY_REUSE_TESTS_CORE_OFFICE_LIBRARY_H_
#define POLICY_REUSE_TESTS_CORE_OFFICE_LIBRARY_H_

#include <vector>

#include "common/converged_policy.h"
#include "common/environment.h"
#include "common/office.h"
#include "common/parallel.h"
#include "common/q_table.h"

namespace policy_reuse::testing {

// Pi1..Pi4, seeds 1000..1003 as in paper_results_test.cc.
inline const std::vector<QTable>& OfficePastPolicies() {
  static const std::vector<QTable>* const past = [] {
    auto* p = new std::vector<QTable>(4);
    ParallelFor(4, 2, [&](int i) {
      const Environment env = *Environment::Create(OfficeMap(), OfficePastTask(i + 1));
      (*p)[i] = LearnConvergedPolicy(env, 1000 + i);
    });
    return p;
  }();
  return *past;
}

inline std::vector<const QTable*> OfficeCandidates() {
  std::vector<const QTable*> c;
  for (const QTable& q : OfficePastPolicies()) c.push_back(&q);
  return c;
}

inline Environment OmegaEnvironment() {
  return *Environment::Create(OfficeMap(), OfficeTaskOmega());
}

}  // namespace policy_reuse::testing

#endif  // POLICY_REUSE_TESTS_CORE_OFFICE_LIBRARY_H_
