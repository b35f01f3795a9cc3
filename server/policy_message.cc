#include "server/policy_message.h"

#include "common/policy_codec.h"
#include "server/events.h"
#include "server/names.h"

namespace policy_reuse::server {

PolicyDescription DescribeImport(const std::string& policy_id, const pb::Policy& uploaded) {
  return {policy_id, uploaded.domain(), uploaded.task(), uploaded.display_name(),
          uploaded.labels()};
}

PolicyDescription DescribeLearned(const pb::JobSpec& spec) {
  return {spec.policy_id(), spec.domain(), spec.task(), spec.policy_display_name(),
          spec.policy_labels()};
}

pb::Policy NewPolicyMessage(const PolicyDescription& description, const QTable& q,
                            absl::string_view q_binary, double measured_gain) {
  pb::Policy policy;
  policy.set_name(PolicyName(description.policy_id));
  policy.set_domain(description.domain);
  *policy.mutable_task() = description.task;
  policy.set_display_name(description.display_name);
  *policy.mutable_labels() = description.labels;
  policy.set_measured_gain(measured_gain);
  policy.set_num_states(q.num_states());
  // q_binary is an encoding of q, so its trailer is its checksum (the store
  // computes its own from the bytes it stores, in any case).
  policy.set_checksum(QTableChecksumTrailer(q_binary));
  *policy.mutable_create_time() = Now();
  return policy;
}

pb::Provenance ProvenanceOf(const pb::Job& job) {
  const pb::JobSpec& spec = job.spec();
  pb::Provenance provenance;
  provenance.set_job(job.name());
  provenance.set_seed(spec.seed().value());
  pb::LearningParameters* p = provenance.mutable_parameters();
  p->set_alpha(spec.alpha().value());
  p->set_gamma(spec.gamma().value());
  p->set_horizon(spec.horizon().value());
  p->set_psi(spec.psi().value());
  p->set_upsilon(spec.upsilon().value());
  return provenance;
}

void FillFullView(const QTable& q, pb::Policy* policy) {
  static constexpr char kLetters[] = {'N', 'E', 'S', 'W'};
  pb::QTable* table = policy->mutable_q_table();
  table->set_num_states(q.num_states());
  table->mutable_values()->Assign(q.values().begin(), q.values().end());
  std::string greedy;
  greedy.reserve(q.num_states());
  for (const Action a : q.GreedyActions()) greedy.push_back(kLetters[a]);
  policy->set_greedy_actions(std::move(greedy));
}

}  // namespace policy_reuse::server
