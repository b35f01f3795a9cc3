// The main flow: a library of past policies, a new task submitted, its gains
// streamed, the learned policy fetched and reused for a second task.
#include <set>

#include "common/office.h"
#include "common/policy_codec.h"
#include "gtest/gtest.h"
#include "tests/service/test_util.h"

namespace policy_reuse::testing {
namespace {

class FlowTest : public ServiceTest {};

TEST_F(FlowTest, SubmitWatchFetchAndReuse) {
  ImportOfficeLibrary(*stub_);
  pb::JobSpec spec = OfficeSpec(12, 15);  // Omega.
  spec.set_policy_id("omega-learned");
  const pb::Job job = Submit(*stub_, spec);
  EXPECT_EQ(job.state(), pb::JOB_STATE_QUEUED);
  EXPECT_EQ(job.spec().candidate_policies_size(), 4);  // Defaults to the whole library.
  EXPECT_EQ(job.spec().total_trials().value(), 2000);
  EXPECT_EQ(job.spec().selection_trials().value(), 100);

  const WatchResult watched = Watch(*stub_, job.name());
  ASSERT_TRUE(watched.status.ok()) << watched.status.error_message();
  ExpectGapless(watched.events);
  EXPECT_EQ(CountTrialEvents(watched.events), 2000);
  ASSERT_TRUE(watched.events.front().has_state_change());
  EXPECT_EQ(watched.events.front().state_change().state(), pb::JOB_STATE_QUEUED);
  ASSERT_TRUE(watched.events.back().has_state_change());
  EXPECT_EQ(watched.events.back().state_change().state(), pb::JOB_STATE_SUCCEEDED);

  // Selection scores every candidate on 25 trials, in order, then reuse.
  std::vector<std::string> scored;
  std::string best;  // The first candidate of highest W_i.
  double best_score = 0;
  std::string selected;
  int selection_trials = 0;
  double last_average = 0;
  int last_trial = 0;
  for (const pb::JobEvent& e : watched.events) {
    if (e.has_candidate_scored()) {
      scored.push_back(e.candidate_scored().policy());
      if (best.empty() || e.candidate_scored().similarity() > best_score) {
        best = e.candidate_scored().policy();
        best_score = e.candidate_scored().similarity();
      }
    }
    if (e.has_selected()) selected = e.selected().policy();
    if (e.has_trial()) {
      EXPECT_EQ(e.trial().trial(), last_trial + 1);
      last_trial = e.trial().trial();
      last_average = e.trial().average_gain();
      if (e.trial().phase() == pb::PHASE_SELECTION) ++selection_trials;
      if (e.trial().phase() == pb::PHASE_REUSE) {
        EXPECT_EQ(e.trial().candidate_policy(), selected);
      }
    }
  }
  EXPECT_EQ(scored, (std::vector<std::string>{"policies/omega1", "policies/omega2",
                                              "policies/omega3", "policies/omega4"}));
  EXPECT_EQ(selection_trials, 100);
  // Policy Reuse picks the most similar candidate. Which one that is, is a
  // random outcome of one seed (Omega4 in most runs, not all); the paper's
  // result over many runs is checked in tests/core/paper_results_test.cc.
  EXPECT_EQ(selected, best);

  grpc::ClientContext get_context;
  pb::GetJobRequest get;
  get.set_name(job.name());
  pb::Job done;
  ASSERT_TRUE(stub_->GetJob(&get_context, get, &done).ok());
  EXPECT_EQ(done.state(), pb::JOB_STATE_SUCCEEDED);
  EXPECT_EQ(done.result().chosen_policy(), selected);
  EXPECT_EQ(done.result().scores_size(), 4);
  EXPECT_EQ(done.result().learned_policy(), "policies/omega-learned");
  EXPECT_NEAR(done.result().average_gain(), last_average, 1e-12);
  EXPECT_GT(done.result().test_gain(), 0.3);  // Greedy on Omega reaches the goal.
  EXPECT_EQ(done.progress().trials_done(), 2000);
  EXPECT_EQ(done.last_sequence(), watched.events.back().sequence());

  // Fetch the learned policy, with its table, and export it both ways.
  grpc::ClientContext policy_context;
  pb::GetPolicyRequest get_policy;
  get_policy.set_name("policies/omega-learned");
  get_policy.set_view(pb::POLICY_VIEW_FULL);
  pb::Policy learned;
  ASSERT_TRUE(stub_->GetPolicy(&policy_context, get_policy, &learned).ok());
  EXPECT_EQ(learned.provenance().job(), job.name());
  EXPECT_EQ(learned.provenance().seed(), 7u);
  EXPECT_EQ(learned.q_table().values_size(), 504 * 4);
  EXPECT_EQ(learned.greedy_actions().size(), 504u);
  EXPECT_DOUBLE_EQ(learned.measured_gain(), done.result().test_gain());

  grpc::ClientContext export_context;
  pb::ExportPolicyRequest export_request;
  export_request.set_name("policies/omega-learned");
  auto reader = stub_->ExportPolicy(&export_context, export_request);
  std::string bytes;
  pb::ExportPolicyResponse chunk;
  while (reader->Read(&chunk)) bytes += chunk.data();
  ASSERT_TRUE(reader->Finish().ok());
  auto decoded = DecodeQTableBinary(bytes);
  ASSERT_TRUE(decoded.ok()) << decoded.status();
  for (int i = 0; i < learned.q_table().values_size(); ++i) {
    ASSERT_EQ(decoded->values()[i], learned.q_table().values(i));
  }

  // Reuse the learned policy alone for a nearby task: it is the only
  // candidate, so it is chosen, and the new policy joins the library.
  pb::JobSpec second = OfficeSpec(13, 16, 8);
  second.add_candidate_policies("policies/omega-learned");
  const pb::Job job2 = Submit(*stub_, second);
  const WatchResult watched2 = Watch(*stub_, job2.name());
  ASSERT_TRUE(watched2.status.ok());
  const pb::Job done2 = WaitForState(*stub_, job2.name(), pb::JOB_STATE_SUCCEEDED);
  EXPECT_EQ(done2.result().chosen_policy(), "policies/omega-learned");
  EXPECT_EQ(done2.result().learned_policy(), "policies/job-" + job2.name().substr(5));
  // Reusing a policy of the neighbouring cell pays off from the first trials.
  EXPECT_GT(done2.result().average_gain(), 0.2);

  grpc::ClientContext list_context;
  pb::ListPoliciesRequest list;
  list.set_domain("domains/office");
  pb::ListPoliciesResponse listed;
  ASSERT_TRUE(stub_->ListPolicies(&list_context, list, &listed).ok());
  EXPECT_EQ(listed.policies_size(), 6);
}

TEST_F(FlowTest, SameSeedGivesTheSameCurve) {
  ImportOfficeLibrary(*stub_);
  pb::JobSpec spec = OfficeSpec(12, 15, 42);
  spec.set_skip_library(true);
  const pb::Job a = Submit(*stub_, spec);
  const pb::Job b = Submit(*stub_, spec);
  spec.mutable_seed()->set_value(43);
  const pb::Job c = Submit(*stub_, spec);
  const auto gains = [&](const pb::Job& job) {
    std::vector<double> out;
    for (const auto& e : Watch(*stub_, job.name()).events) {
      if (e.has_trial()) out.push_back(e.trial().gain());
    }
    return out;
  };
  const std::vector<double> ga = gains(a);
  EXPECT_EQ(ga.size(), 2000u);
  EXPECT_EQ(ga, gains(b));
  EXPECT_NE(ga, gains(c));
  // skip_library: nothing new in the library.
  const pb::Job done = WaitForState(*stub_, a.name(), pb::JOB_STATE_SUCCEEDED);
  EXPECT_TRUE(done.result().learned_policy().empty());
}

TEST_F(FlowTest, EmptyLibraryLearnsFromScratch) {
  const pb::Job job = Submit(*stub_, OfficeSpec(12, 15));
  EXPECT_TRUE(job.spec().from_scratch());
  const WatchResult watched = Watch(*stub_, job.name());
  ASSERT_TRUE(watched.status.ok());
  for (const auto& e : watched.events) {
    if (e.has_trial()) {
      EXPECT_EQ(e.trial().phase(), pb::PHASE_SCRATCH);
      EXPECT_TRUE(e.trial().candidate_policy().empty());
    }
    EXPECT_FALSE(e.has_selected());
  }
  EXPECT_EQ(CountTrialEvents(watched.events), 2000);
}

TEST_F(FlowTest, RequestIdMakesSubmitIdempotent) {
  pb::SubmitTaskRequest request;
  *request.mutable_spec() = OfficeSpec(12, 15);
  request.set_request_id("retry-me");
  pb::Job first, second;
  {
    grpc::ClientContext context;
    ASSERT_TRUE(stub_->SubmitTask(&context, request, &first).ok());
  }
  {
    grpc::ClientContext context;
    ASSERT_TRUE(stub_->SubmitTask(&context, request, &second).ok());
  }
  EXPECT_EQ(first.name(), second.name());
  grpc::ClientContext context;
  pb::ListJobsResponse jobs;
  ASSERT_TRUE(stub_->ListJobs(&context, pb::ListJobsRequest(), &jobs).ok());
  EXPECT_EQ(jobs.jobs_size(), 1);
}

}  // namespace
}  // namespace policy_reuse::testing
