// How each resource of the API looks in table output: one row per item for
// list commands, a "Key: value" block for get commands.
#ifndef POLICY_REUSE_CLIENT_DESCRIBE_H_
#define POLICY_REUSE_CLIENT_DESCRIBE_H_

#include <ostream>
#include <string>
#include <vector>

#include "policyreuse/v1/policy_reuse.pb.h"

namespace prclient {

// "RUNNING", "REUSE": the enum names without their JOB_STATE_ / PHASE_
// prefix, for people (JSON output keeps the full names).
std::string StateName(policyreuse::v1::JobState state);
std::string PhaseName(policyreuse::v1::Phase phase);
// A failed job's error: "DATA_LOSS: the stored job does not parse".
std::string ErrorText(const policyreuse::v1::Status& error);

void PrintJobsTable(std::ostream& out, const std::vector<policyreuse::v1::Job>& jobs);
void PrintJobDetails(std::ostream& out, const policyreuse::v1::Job& job);
// The end of a job as --follow shows it: state, error or result and scores.
void PrintJobOutcome(std::ostream& out, const policyreuse::v1::Job& job);

void PrintPoliciesTable(std::ostream& out, const std::vector<policyreuse::v1::Policy>& policies);
// `domain` may be null; when given and the policy has its FULL view, the
// greedy actions are drawn on the domain's map.
void PrintPolicyDetails(std::ostream& out, const policyreuse::v1::Policy& policy,
                        const policyreuse::v1::Domain* domain);

void PrintDomainsTable(std::ostream& out, const std::vector<policyreuse::v1::Domain>& domains);
void PrintDomainDetails(std::ostream& out, const policyreuse::v1::Domain& domain);

// The greedy action of each free cell as an arrow (^ > v <), walls as '#'
// and goals as 'G', one text line per map row. Empty when the policy's
// greedy_actions do not cover the map (then there is nothing to draw on).
std::string RenderGreedyMap(const policyreuse::v1::Domain& domain,
                            const policyreuse::v1::Policy& policy);

}  // namespace prclient

#endif  // POLICY_REUSE_CLIENT_DESCRIBE_H_
