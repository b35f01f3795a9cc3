// The reuse methods through the API (issue 8, phase 2), on real prserver
// processes: every method ends SUCCEEDED with its per-candidate report, PRQ
// picks a similar policy on office, a default submit works on a library
// larger than K_s (the prior takes the top m), PLPR's `novel` rule drops a
// near-duplicate and keeps a novel policy, a prq job restarted mid-run ends
// with the result of an uninterrupted one, a prq or bandit job streams each
// trial's policy choice (W_j, probabilities, live policies), and bad values are
// INVALID_ARGUMENT naming the field.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <map>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "common/office.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/service/test_util.h"

namespace policy_reuse::testing {
namespace {

using ::testing::AnyOf;
using ::testing::HasSubstr;

class MethodsTest : public ServiceTest {};

pb::JobSpec MethodSpec(pb::ReuseMethod method, uint64_t seed = 7) {
  pb::JobSpec spec = OfficeSpec(12, 15, seed);
  spec.set_method(method);
  spec.set_skip_library(true);
  return spec;
}

TEST_F(MethodsTest, EveryMethodSucceedsWithItsCandidateReport) {
  ImportOfficeLibrary(*stub_);
  for (const pb::ReuseMethod method : {pb::REUSE_METHOD_TABLE2, pb::REUSE_METHOD_PRQ,
                                       pb::REUSE_METHOD_BANDIT, pb::REUSE_METHOD_SCRATCH}) {
    SCOPED_TRACE(pb::ReuseMethod_Name(method));
    const pb::Job job = RunToEnd(*stub_, MethodSpec(method));
    ASSERT_EQ(job.state(), pb::JOB_STATE_SUCCEEDED) << job.error().message();
    const pb::JobResult& r = job.result();
    EXPECT_EQ(r.method(), method);
    EXPECT_EQ(job.spec().method(), method);
    EXPECT_FALSE(r.has_library_decision() && r.library_decision().keep());  // skip_library.
    if (method == pb::REUSE_METHOD_SCRATCH) {
      EXPECT_TRUE(job.spec().from_scratch());
      EXPECT_EQ(r.candidates_size(), 0);
      EXPECT_EQ(r.new_policy().trials(), 2000);
      continue;
    }
    ASSERT_EQ(r.candidates_size(), 4);
    int chosen = 0;
    int trials = 0;
    for (const pb::CandidateReport& c : r.candidates()) {
      EXPECT_GT(c.trials(), 0) << c.policy();
      EXPECT_LE(c.w_low(), c.w()) << c.policy();
      EXPECT_GE(c.w_high(), c.w()) << c.policy();
      EXPECT_LE(c.w_low(), c.w_high()) << c.policy();
      trials += c.trials();
      if (c.chosen()) {
        ++chosen;
        EXPECT_EQ(c.policy(), r.chosen_policy());
      }
    }
    EXPECT_EQ(chosen, 1);
    if (method == pb::REUSE_METHOD_TABLE2) {
      for (const pb::CandidateReport& c : r.candidates()) EXPECT_EQ(c.trials(), 25);
      EXPECT_EQ(r.scores_size(), 4);
    }
    if (method == pb::REUSE_METHOD_BANDIT) {  // K_s, all selection.
      EXPECT_EQ(trials, 100);
    }
    if (method == pb::REUSE_METHOD_PRQ) {
      // Every episode is a candidate's or Pi_Omega's.
      EXPECT_EQ(trials + r.new_policy().trials(), 2000);
    }
  }
}

TEST_F(MethodsTest, PrqOnOfficePicksPi4OrPi1) {
  ImportOfficeLibrary(*stub_);
  const pb::Job job = RunToEnd(*stub_, MethodSpec(pb::REUSE_METHOD_PRQ, 3));
  ASSERT_EQ(job.state(), pb::JOB_STATE_SUCCEEDED) << job.error().message();
  EXPECT_THAT(job.result().chosen_policy(), AnyOf("policies/omega4", "policies/omega1"));
  // Its trial events name the policy that acted: past ones, and Pi_Omega
  // (no candidate_policy) in the reuse phase.
  const WatchResult watch = Watch(*stub_, job.name());
  int omega_trials = 0;
  int past_trials = 0;
  for (const pb::JobEvent& e : watch.events) {
    if (!e.has_trial()) continue;
    (e.trial().candidate_policy().empty() ? omega_trials : past_trials) += 1;
  }
  EXPECT_EQ(omega_trials, job.result().new_policy().trials());
  EXPECT_EQ(omega_trials + past_trials, 2000);
}

TEST_F(MethodsTest, DefaultSubmitOnALibraryLargerThanKsUsesThePrior) {
  // 120 policies > K_s = 100: before issue 8 this submit was INVALID_ARGUMENT.
  const GridMap& map = OfficeMap();
  int imported = 0;
  for (int y = 0; y < map.height() && imported < 119; ++y) {
    for (int x = 0; x < map.width() && imported < 119; ++x) {
      if (map.IsWall(x, y) || (x == 12 && (y == 15 || y == 14))) continue;
      if (std::abs(x - 12) + std::abs(y - 15) < 6) continue;  // None near Omega but `near`.
      ImportOffice(*stub_, absl::StrCat("p", imported), x, y,
                   ConvergedOfficePolicy(1 + imported % 4));
      ++imported;
    }
  }
  ASSERT_EQ(imported, 119);
  ImportOffice(*stub_, "near", 12, 14, ConvergedOfficePolicy(4));
  pb::JobSpec spec = OfficeSpec(12, 15);
  spec.set_skip_library(true);
  const pb::Job job = RunToEnd(*stub_, spec);
  ASSERT_EQ(job.state(), pb::JOB_STATE_SUCCEEDED) << job.error().message();
  const pb::JobSpec& normalized = job.spec();
  ASSERT_TRUE(normalized.has_prior());
  EXPECT_EQ(normalized.prior().library_size(), 120);
  EXPECT_EQ(normalized.candidate_policies_size(), 4);  // m = K_s / 25.
  EXPECT_EQ(normalized.prior().not_considered(), 116);
  ASSERT_EQ(normalized.prior().considered_size(), 4);
  EXPECT_EQ(normalized.prior().considered(0).policy(), "policies/near");
  EXPECT_DOUBLE_EQ(normalized.prior().considered(0).goal_distance(), 1.0);
  for (int i = 0; i < 4; ++i) {
    EXPECT_EQ(normalized.prior().considered(i).policy(), normalized.candidate_policies(i));
    EXPECT_FALSE(normalized.prior().considered(i).reason().empty());
    if (i > 0) {
      EXPECT_LE(normalized.prior().considered(i - 1).goal_distance(),
                normalized.prior().considered(i).goal_distance());
    }
  }
  EXPECT_FALSE(normalized.prior().summary().empty());
  EXPECT_EQ(job.result().candidates_size(), 4);
}

TEST_F(MethodsTest, PriorLabelsRankPoliciesWithMatchingLabelsFirst) {
  // Omega1..Omega4 and `near`, next to Omega's goal; omega2 and omega3 (far
  // from Omega) carry labels.
  const auto import = [&](const std::string& id, int i, int x, int y,
                          std::map<std::string, std::string> labels) {
    pb::ImportPolicyRequest request;
    request.set_policy_id(id);
    pb::Policy* p = request.mutable_policy();
    p->set_domain("domains/office");
    *p->mutable_task() = TaskAt(x, y);
    p->mutable_labels()->insert(labels.begin(), labels.end());
    const QTable& q = ConvergedOfficePolicy(i);
    p->mutable_q_table()->set_num_states(q.num_states());
    for (double v : q.values()) p->mutable_q_table()->add_values(v);
    pb::Policy response;
    const grpc::Status s = ImportStream(*stub_, {request}, &response);
    ASSERT_TRUE(s.ok()) << s.error_message();
  };
  for (int i = 1; i <= 4; ++i) {
    const Task t = OfficePastTask(i);
    std::map<std::string, std::string> labels;
    if (i == 2) labels = {{"team", "nav"}};
    if (i == 3) labels = {{"team", "nav"}, {"room", "b"}};
    import("omega" + std::to_string(i), i, t.goals[0].x, t.goals[0].y, labels);
  }
  import("near", 4, 12, 14, {});
  // K_s = 4 < 5 policies: the prior ranks, for one candidate.
  pb::JobSpec spec = OfficeSpec(12, 15);
  spec.mutable_total_trials()->set_value(200);
  spec.mutable_selection_trials()->set_value(4);
  spec.set_skip_library(true);
  const pb::Job plain = RunToEnd(*stub_, spec);
  ASSERT_EQ(plain.state(), pb::JOB_STATE_SUCCEEDED) << plain.error().message();
  ASSERT_EQ(plain.spec().candidate_policies_size(), 1);
  EXPECT_EQ(plain.spec().candidate_policies(0), "policies/near");

  (*spec.mutable_prior_labels())["team"] = "nav";
  (*spec.mutable_prior_labels())["room"] = "b";
  const pb::Job labelled = RunToEnd(*stub_, spec);
  ASSERT_EQ(labelled.state(), pb::JOB_STATE_SUCCEEDED) << labelled.error().message();
  EXPECT_EQ(labelled.spec().prior_labels().size(), 2u);
  ASSERT_EQ(labelled.spec().candidate_policies_size(), 1);
  EXPECT_EQ(labelled.spec().candidate_policies(0), "policies/omega3");  // Both labels.
  const pb::LibraryPrior& prior = labelled.spec().prior();
  ASSERT_EQ(prior.considered_size(), 1);
  EXPECT_EQ(prior.considered(0).labels_matched(), 2);
  EXPECT_THAT(prior.considered(0).reason(),
              HasSubstr("2 of the 2 labels named (room=b, team=nav)"));
  EXPECT_THAT(prior.summary(), HasSubstr("labels named"));

  // One label: omega2 and omega3 match it; the nearer to Omega's goal wins.
  spec.mutable_prior_labels()->erase("room");
  const pb::Job one = RunToEnd(*stub_, spec);
  ASSERT_EQ(one.state(), pb::JOB_STATE_SUCCEEDED) << one.error().message();
  ASSERT_EQ(one.spec().candidate_policies_size(), 1);
  EXPECT_THAT(one.spec().candidate_policies(0), AnyOf("policies/omega2", "policies/omega3"));
  EXPECT_EQ(one.spec().prior().considered(0).labels_matched(), 1);

  // Bad labels name the field.
  (*spec.mutable_prior_labels())["Bad Key"] = "x";
  const grpc::Status bad = TrySubmit(*stub_, spec);
  EXPECT_EQ(bad.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_THAT(bad.error_message(), HasSubstr("spec.prior_labels"));
}

TEST_F(MethodsTest, NovelDropsANearDuplicateAndKeepsANovelPolicy) {
  ImportOfficeLibrary(*stub_);
  const int before = PolicyCount(*stub_);
  // Omega_4 again, with its own policy in the library.
  const Task omega4 = OfficePastTask(4);
  pb::JobSpec duplicate = OfficeSpec(omega4.goals[0].x, omega4.goals[0].y, 1);
  duplicate.set_method(pb::REUSE_METHOD_PRQ);
  duplicate.set_library(pb::LIBRARY_RULE_NOVEL);
  const pb::Job dropped = RunToEnd(*stub_, duplicate);
  ASSERT_EQ(dropped.state(), pb::JOB_STATE_SUCCEEDED) << dropped.error().message();
  const pb::LibraryDecision& d = dropped.result().library_decision();
  EXPECT_EQ(d.rule(), pb::LIBRARY_RULE_NOVEL);
  EXPECT_FALSE(d.keep()) << d.reason();
  EXPECT_DOUBLE_EQ(d.delta(), 0.5);
  EXPECT_EQ(d.max_past_policy(), "policies/omega4") << d.reason();
  EXPECT_GE(d.max_past_w(), d.threshold());
  EXPECT_TRUE(dropped.result().learned_policy().empty());
  EXPECT_EQ(PolicyCount(*stub_), before);

  // Omega with only the two far policies: novel, kept, the decision on it.
  pb::JobSpec far = OfficeSpec(12, 15, 1);
  far.set_method(pb::REUSE_METHOD_PRQ);
  far.set_library(pb::LIBRARY_RULE_NOVEL);
  far.add_candidate_policies("policies/omega2");
  far.add_candidate_policies("policies/omega3");
  const pb::Job kept = RunToEnd(*stub_, far);
  ASSERT_EQ(kept.state(), pb::JOB_STATE_SUCCEEDED) << kept.error().message();
  EXPECT_TRUE(kept.result().library_decision().keep()) << kept.result().library_decision().reason();
  ASSERT_FALSE(kept.result().learned_policy().empty());
  pb::GetPolicyRequest get;
  get.set_name(kept.result().learned_policy());
  grpc::ClientContext context;
  pb::Policy policy;
  ASSERT_TRUE(stub_->GetPolicy(&context, get, &policy).ok());
  EXPECT_TRUE(policy.library_decision().keep());
  EXPECT_EQ(policy.library_decision().reason(), kept.result().library_decision().reason());
  EXPECT_EQ(PolicyCount(*stub_), before + 1);
}

TEST_F(MethodsTest, NeverStoresNothingAndSaysWhy) {
  ImportOfficeLibrary(*stub_);
  const int before = PolicyCount(*stub_);
  pb::JobSpec spec = OfficeSpec(12, 15);
  spec.set_library(pb::LIBRARY_RULE_NEVER);
  const pb::Job job = RunToEnd(*stub_, spec);
  ASSERT_EQ(job.state(), pb::JOB_STATE_SUCCEEDED) << job.error().message();
  EXPECT_FALSE(job.result().library_decision().keep());
  EXPECT_EQ(job.result().library_decision().rule(), pb::LIBRARY_RULE_NEVER);
  EXPECT_TRUE(job.result().learned_policy().empty());
  EXPECT_EQ(PolicyCount(*stub_), before);
}

TEST_F(MethodsTest, RestartedPrqJobEndsAsAnUninterruptedOne) {
  ImportOfficeLibrary(*stub_);
  pb::JobSpec spec = MethodSpec(pb::REUSE_METHOD_PRQ, 11);
  spec.mutable_total_trials()->set_value(400'000);
  const pb::Job reference = RunToEnd(*stub_, spec);
  ASSERT_EQ(reference.state(), pb::JOB_STATE_SUCCEEDED) << reference.error().message();

  const pb::Job job = Submit(*stub_, spec);
  WaitForTrials(*stub_, job.name(), 1001);  // Restart while it runs.
  Restart();
  const pb::Job resumed = WaitForState(*stub_, job.name(), pb::JOB_STATE_SUCCEEDED);
  ASSERT_EQ(resumed.state(), pb::JOB_STATE_SUCCEEDED) << resumed.error().message();
  ASSERT_GE(resumed.restarts(), 1) << "the job ended before the restart; make it longer";
  EXPECT_EQ(resumed.result().chosen_policy(), reference.result().chosen_policy());
  EXPECT_EQ(resumed.result().average_gain(), reference.result().average_gain());
  EXPECT_EQ(resumed.result().test_gain(), reference.result().test_gain());
  ASSERT_EQ(resumed.result().candidates_size(), reference.result().candidates_size());
  for (int i = 0; i < resumed.result().candidates_size(); ++i) {
    EXPECT_EQ(resumed.result().candidates(i).w(), reference.result().candidates(i).w());
    EXPECT_EQ(resumed.result().candidates(i).trials(), reference.result().candidates(i).trials());
  }
  // The resumed job's events are one gapless sequence, and their policy
  // choices are those of the uninterrupted run (compared over the first
  // 50,000 events: the restart, the rows regenerated and dropped, and
  // many rows after).
  const WatchResult watch = WatchBatches(*stub_, job.name());
  ExpectGapless(watch.events);
  EXPECT_EQ(CountTrialEvents(watch.events), 400'000);
  const WatchResult expected = Watch(*stub_, reference.name(), 0, 50'000);
  int differ = 0, compared = 0;
  for (size_t i = 0, j = 0; i < watch.events.size() && j < expected.events.size(); ++i, ++j) {
    while (i < watch.events.size() && !watch.events[i].has_trial()) ++i;
    while (j < expected.events.size() && !expected.events[j].has_trial()) ++j;
    if (i == watch.events.size() || j == expected.events.size()) break;
    ++compared;
    if (watch.events[i].trial().choice().SerializeAsString() !=
        expected.events[j].trial().choice().SerializeAsString())
      ++differ;
  }
  EXPECT_GT(compared, 49'000);
  EXPECT_EQ(differ, 0);
}

// Checks every trial event of a PRQ job against PRQ's formulas: the policy
// used (as a number and a name), W_j the mean gain of the trials j acted
// in, and P(j) = exp(tau W_j) / sum_p exp(tau W_p) with W before the trial
// and tau = tau_0 + k delta_tau. Returns how many trials it checked.
int ExpectPrqChoices(const std::vector<pb::JobEvent>& events, const pb::JobSpec& spec) {
  const int n = spec.candidate_policies_size();
  std::vector<double> w(n + 1, 0.0), sum(n + 1, 0.0);
  std::vector<int> count(n + 1, 0);
  std::vector<int> all(n + 1);
  for (int j = 0; j <= n; ++j) all[j] = j;
  int trials = 0;
  for (const pb::JobEvent& e : events) {
    if (!e.has_trial()) continue;
    const pb::TrialEvent& t = e.trial();
    SCOPED_TRACE(absl::StrCat("trial ", t.trial()));
    ++trials;
    EXPECT_EQ(t.trial(), trials);
    if (!t.has_choice()) {
      ADD_FAILURE() << "no choice";
      return trials;
    }
    const pb::PolicyChoice& c = t.choice();
    EXPECT_EQ(c.policy() == n ? "" : spec.candidate_policies(c.policy()), t.candidate_policy());
    EXPECT_EQ(std::vector<int>(c.live().begin(), c.live().end()), all);
    const double tau = spec.method_options().tau_initial().value() +
                       (t.trial() - 1) * spec.method_options().tau_step().value();
    EXPECT_DOUBLE_EQ(c.tau().value(), tau);
    EXPECT_EQ(c.probabilities_size(), n + 1);
    EXPECT_EQ(c.w_size(), n + 1);
    if (c.probabilities_size() != n + 1 || c.w_size() != n + 1) return trials;
    // The same ratio with max_p W_p taken out of every exponent, so that no
    // exp overflows at a large tau.
    const double top = *std::max_element(w.begin(), w.end());
    double denominator = 0;
    for (int j = 0; j <= n; ++j) denominator += std::exp(tau * (w[j] - top));
    for (int j = 0; j <= n; ++j) {
      EXPECT_NEAR(c.probabilities(j), std::exp(tau * (w[j] - top)) / denominator, 1e-12) << j;
    }
    sum[c.policy()] += t.gain();
    ++count[c.policy()];
    w[c.policy()] = sum[c.policy()] / count[c.policy()];
    for (int j = 0; j <= n; ++j) EXPECT_DOUBLE_EQ(c.w(j), w[j]) << j;
    if (::testing::Test::HasFailure()) return trials;  // One trial's failures are enough.
  }
  return trials;
}

TEST_F(MethodsTest, PrqStreamsEachTrialsPolicyWAndProbabilities) {
  ImportOfficeLibrary(*stub_);
  pb::JobSpec spec = MethodSpec(pb::REUSE_METHOD_PRQ, 5);
  // Several stored batches (4096 events each), so that W carries across
  // rows; a large step, so the probabilities move far from uniform.
  spec.mutable_total_trials()->set_value(10'000);
  spec.mutable_method_options()->mutable_tau_step()->set_value(0.5);
  const pb::Job job = RunToEnd(*stub_, spec);
  ASSERT_EQ(job.state(), pb::JOB_STATE_SUCCEEDED) << job.error().message();
  const WatchResult batches = WatchBatches(*stub_, job.name());
  EXPECT_EQ(ExpectPrqChoices(batches.events, job.spec()), 10'000);
  // The final W are the result's.
  const pb::JobEvent* last = nullptr;
  for (const pb::JobEvent& e : batches.events)
    if (e.has_trial()) last = &e;
  ASSERT_NE(last, nullptr);
  for (int i = 0; i < job.result().candidates_size(); ++i)
    EXPECT_EQ(last->trial().choice().w(i), job.result().candidates(i).w()) << i;

  // WatchJob from the middle of a row gives the same events; so does the
  // store after a restart.
  const WatchResult middle = Watch(*stub_, job.name(), 6000);
  Restart();
  const WatchResult restarted = WatchBatches(*stub_, job.name());
  ASSERT_EQ(restarted.events.size(), batches.events.size());
  ASSERT_EQ(middle.events.size(), batches.events.size() - 6000);
  for (size_t i = 0; i < batches.events.size(); ++i) {
    ASSERT_EQ(restarted.events[i].SerializeAsString(), batches.events[i].SerializeAsString()) << i;
    if (i >= 6000) {
      ASSERT_EQ(middle.events[i - 6000].trial().SerializeAsString(),
                batches.events[i].trial().SerializeAsString())
          << i;
    }
  }
}

TEST_F(MethodsTest, BanditStreamsItsLiveArmsAndW) {
  ImportOfficeLibrary(*stub_);
  const pb::Job job = RunToEnd(*stub_, MethodSpec(pb::REUSE_METHOD_BANDIT, 3));
  ASSERT_EQ(job.state(), pb::JOB_STATE_SUCCEEDED) << job.error().message();
  const WatchResult watch = WatchBatches(*stub_, job.name());
  int chosen = -1;
  for (int i = 0; i < job.result().candidates_size(); ++i)
    if (job.result().candidates(i).chosen()) chosen = i;
  ASSERT_GE(chosen, 0);
  int selection = 0, reuse = 0;
  for (const pb::JobEvent& e : watch.events) {
    if (!e.has_trial()) continue;
    const pb::PolicyChoice& c = e.trial().choice();
    SCOPED_TRACE(absl::StrCat("trial ", e.trial().trial()));
    ASSERT_EQ(c.w_size(), 5);
    ASSERT_EQ(c.probabilities_size(), 5);
    const std::vector<int> live(c.live().begin(), c.live().end());
    if (e.trial().phase() == pb::PHASE_SELECTION) {
      // Successive halving: 4 arms for round 1 (48 trials), then 2; pulled
      // in turns, a fixed schedule, so probability 1 and no tau.
      ++selection;
      EXPECT_EQ(live.size(), selection <= 48 ? 4u : 2u);
      EXPECT_THAT(live, ::testing::Contains(c.policy()));
      EXPECT_EQ(c.probabilities(c.policy()), 1.0);
      EXPECT_FALSE(c.has_tau());
    } else {
      ++reuse;
      EXPECT_EQ(live, (std::vector<int>{chosen, 4}));
      EXPECT_TRUE(c.has_tau());
      EXPECT_NEAR(c.probabilities(chosen) + c.probabilities(4), 1.0, 1e-12);
    }
  }
  EXPECT_EQ(selection, 100);
  EXPECT_EQ(reuse, 1900);
}

TEST_F(MethodsTest, BadValuesAreInvalidArgumentNamingTheField) {
  ImportOfficeLibrary(*stub_);
  const auto expect_invalid = [&](const pb::JobSpec& spec, const std::string& field) {
    const grpc::Status s = TrySubmit(*stub_, spec);
    EXPECT_EQ(s.error_code(), grpc::StatusCode::INVALID_ARGUMENT) << field;
    EXPECT_THAT(s.error_message(), HasSubstr(field));
  };
  pb::JobSpec spec = OfficeSpec(12, 15);
  spec.set_method(static_cast<pb::ReuseMethod>(99));
  expect_invalid(spec, "spec.method");
  spec = OfficeSpec(12, 15);
  spec.set_library(static_cast<pb::LibraryRule>(42));
  expect_invalid(spec, "spec.library");
  spec = OfficeSpec(12, 15);
  spec.set_library(pb::LIBRARY_RULE_NOVEL);
  spec.mutable_library_delta()->set_value(1.5);
  expect_invalid(spec, "spec.library_delta");
  spec = OfficeSpec(12, 15);
  spec.mutable_library_delta()->set_value(0.5);  // Only with novel.
  expect_invalid(spec, "spec.library_delta");
  spec = OfficeSpec(12, 15);
  spec.mutable_method_options()->mutable_tau_step()->set_value(0.1);  // table2 has none.
  expect_invalid(spec, "spec.method_options");
  spec = MethodSpec(pb::REUSE_METHOD_PRQ);
  spec.mutable_method_options()->mutable_tau_step()->set_value(-1);
  expect_invalid(spec, "spec.method_options.tau_step");
  spec = MethodSpec(pb::REUSE_METHOD_PRQ);
  spec.mutable_method_options()->set_omega_strategy(static_cast<pb::OmegaStrategy>(7));
  expect_invalid(spec, "spec.method_options.omega_strategy");
  spec = MethodSpec(pb::REUSE_METHOD_BANDIT);
  spec.set_from_scratch(true);
  expect_invalid(spec, "spec.from_scratch");

  // And the defaults a prq job gets are the core's, filled in.
  const pb::Job job = Submit(*stub_, MethodSpec(pb::REUSE_METHOD_PRQ));
  EXPECT_EQ(job.spec().method_options().omega_strategy(), pb::OMEGA_STRATEGY_GREEDY);
  EXPECT_DOUBLE_EQ(job.spec().method_options().tau_step().value(), 0.05);
  EXPECT_DOUBLE_EQ(job.spec().method_options().tau_initial().value(), 0.0);
  EXPECT_EQ(job.spec().library(), pb::LIBRARY_RULE_ALWAYS);
}

}  // namespace
}  // namespace policy_reuse::testing
