// Similarity-matrix jobs (JobSpec.similarity, issue 8) on real prserver
// processes: the office matrix has the structure of shared/domains/README.md
// (Pi4 and Pi1 close to Omega, Pi2 and Pi3 far), is asymmetric, and its
// diagonal is the largest entry of each column; entries stream as events;
// the same seed gives the same matrix, also across a restart; a stored
// matrix ranks the library for the prior; bad requests are INVALID_ARGUMENT
// naming the field.
#include <cmath>
#include <string>
#include <vector>

#include "common/converged_policy.h"
#include "common/office.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/service/test_util.h"

namespace policy_reuse::testing {
namespace {

using ::testing::HasSubstr;

// Omega's own converged policy, learned as ConvergedOfficePolicy learns the
// past ones.
const QTable& OmegaPolicy() {
  static const QTable q = [] {
    Environment env = *Environment::Create(OfficeMap(), OfficeTaskOmega());
    ConvergenceSchedule fast;
    fast.trials_per_alpha = 5000;
    return LearnConvergedPolicy(env, 100, fast);
  }();
  return q;
}

pb::JobSpec SimilaritySpec(int trials = 100, int runs = 5, uint64_t seed = 3) {
  pb::JobSpec spec;
  spec.set_domain("domains/office");
  spec.mutable_similarity()->mutable_trials()->set_value(trials);
  spec.mutable_similarity()->mutable_runs()->set_value(runs);
  spec.mutable_seed()->set_value(seed);
  return spec;
}

// W(Pi_i, Omega_j) of a finished job.
double At(const pb::SimilarityMatrix& m, int i, int j) { return m.mean(i * m.policies_size() + j); }
double SdAt(const pb::SimilarityMatrix& m, int i, int j) {
  return m.stddev(i * m.policies_size() + j);
}

class SimilarityTest : public ServiceTest {
 protected:
  explicit SimilarityTest(std::vector<std::string> flags = {}) : ServiceTest(std::move(flags)) {}

  // omega (Omega's own, goal (12, 15)) and omega1..omega4 (Pi1..Pi4).
  void ImportOfficeWithOmega() {
    ImportOffice(*stub_, "omega", 12, 15, OmegaPolicy());
    ImportOfficeLibrary(*stub_);
  }

  void ExpectInvalid(const pb::JobSpec& spec, const std::string& field) {
    const grpc::Status s = TrySubmit(*stub_, spec);
    EXPECT_EQ(s.error_code(), grpc::StatusCode::INVALID_ARGUMENT)
        << field << ": " << s.error_message();
    EXPECT_THAT(s.error_message(), HasSubstr(field));
  }
};

TEST_F(SimilarityTest, OfficeMatrixShowsThePapersStructure) {
  ImportOfficeWithOmega();
  const pb::Job job = RunToEnd(*stub_, SimilaritySpec());
  ASSERT_EQ(job.state(), pb::JOB_STATE_SUCCEEDED) << job.error().message();
  // Every policy of the domain, in id order, filled in.
  ASSERT_EQ(job.spec().candidate_policies_size(), 5);
  EXPECT_EQ(job.spec().candidate_policies(0), "policies/omega");
  EXPECT_TRUE(job.spec().skip_library());
  const pb::SimilarityMatrix& m = job.result().similarity_matrix();
  ASSERT_EQ(m.policies_size(), 5);
  ASSERT_EQ(m.mean_size(), 25);
  ASSERT_EQ(m.tasks_size(), 5);
  EXPECT_EQ(m.tasks(0).goals(0).x(), 12);
  EXPECT_EQ(m.trials(), 100);
  EXPECT_EQ(m.runs(), 5);
  EXPECT_EQ(job.progress().trials_done(), job.progress().trials_total());
  EXPECT_EQ(job.progress().trials_total(), 25 * 5 * 100);
  EXPECT_TRUE(job.result().learned_policy().empty());

  // Column Omega (0): Pi4 (row 4) and Pi1 (row 1) well above Pi2 and Pi3.
  for (const int near : {1, 4}) {
    for (const int far : {2, 3}) {
      EXPECT_GT(At(m, near, 0), At(m, far, 0) + 0.05) << near << " vs " << far;
    }
  }
  // The diagonal is the largest entry of each column.
  for (int j = 0; j < 5; ++j) {
    for (int i = 0; i < 5; ++i) {
      if (i != j) {
        EXPECT_GT(At(m, j, j), At(m, i, j)) << "column " << j << " row " << i;
      }
    }
  }
  // Asymmetric beyond noise somewhere.
  bool asymmetric = false;
  for (int i = 0; i < 5; ++i) {
    for (int j = 0; j < i; ++j) {
      const double gap = std::abs(At(m, i, j) - At(m, j, i));
      const double noise = 3 * (SdAt(m, i, j) + SdAt(m, j, i)) / std::sqrt(5.0);
      asymmetric |= gap > noise && gap > 0.02;
    }
  }
  EXPECT_TRUE(asymmetric);

  // One event per entry, row-major, with the result's numbers.
  const WatchResult watch = WatchBatches(*stub_, job.name());
  ExpectGapless(watch.events);
  int k = 0;
  for (const pb::JobEvent& e : watch.events) {
    if (!e.has_similarity_entry()) continue;
    const pb::SimilarityEntry& entry = e.similarity_entry();
    EXPECT_EQ(entry.row(), k / 5);
    EXPECT_EQ(entry.column(), k % 5);
    EXPECT_EQ(entry.policy(), m.policies(k / 5));
    EXPECT_EQ(entry.task_policy(), m.policies(k % 5));
    EXPECT_EQ(entry.mean(), m.mean(k));
    EXPECT_EQ(entry.stddev(), m.stddev(k));
    EXPECT_EQ(entry.entries_done(), k + 1);
    EXPECT_EQ(entry.entries_total(), 25);
    ++k;
  }
  EXPECT_EQ(k, 25);
  EXPECT_EQ(CountTrialEvents(watch.events), 0);
}

TEST_F(SimilarityTest, SameSeedSameMatrixAlsoAcrossARestart) {
  ImportOfficeLibrary(*stub_);
  pb::JobSpec spec = SimilaritySpec(400, 10, 5);
  spec.add_candidate_policies("policies/omega4");
  spec.add_candidate_policies("policies/omega2");
  spec.add_candidate_policies("policies/omega1");
  // Two at once, on two workers.
  const pb::Job a = Submit(*stub_, spec);
  const pb::Job b = Submit(*stub_, spec);
  const pb::Job first = WaitForState(*stub_, a.name(), pb::JOB_STATE_SUCCEEDED);
  const pb::Job second = WaitForState(*stub_, b.name(), pb::JOB_STATE_SUCCEEDED);
  ASSERT_EQ(first.state(), pb::JOB_STATE_SUCCEEDED) << first.error().message();
  ASSERT_EQ(second.state(), pb::JOB_STATE_SUCCEEDED) << second.error().message();
  const pb::SimilarityMatrix& reference = first.result().similarity_matrix();
  EXPECT_EQ(reference.policies(0), "policies/omega4");  // The order named.
  ASSERT_EQ(reference.mean_size(), 9);
  EXPECT_THAT(second.result().similarity_matrix().mean(),
              ::testing::ElementsAreArray(reference.mean()));
  EXPECT_THAT(second.result().similarity_matrix().stddev(),
              ::testing::ElementsAreArray(reference.stddev()));

  // Another seed, another matrix.
  pb::JobSpec other = spec;
  other.mutable_seed()->set_value(6);
  const pb::Job third = RunToEnd(*stub_, other);
  EXPECT_NE(third.result().similarity_matrix().mean(0), reference.mean(0));

  // Restarted mid-run: starts over from the seed, ends with the same matrix
  // and one gapless sequence of events.
  pb::JobSpec slow = spec;
  slow.mutable_similarity()->mutable_trials()->set_value(4000);
  const pb::Job slow_reference = RunToEnd(*stub_, slow);
  ASSERT_EQ(slow_reference.state(), pb::JOB_STATE_SUCCEEDED);
  const pb::Job job = Submit(*stub_, slow);
  WaitForTrials(*stub_, job.name(), 1);
  Restart();
  const pb::Job resumed = WaitForState(*stub_, job.name(), pb::JOB_STATE_SUCCEEDED);
  ASSERT_EQ(resumed.state(), pb::JOB_STATE_SUCCEEDED) << resumed.error().message();
  ASSERT_GE(resumed.restarts(), 1) << "the job ended before the restart; make it longer";
  EXPECT_THAT(resumed.result().similarity_matrix().mean(),
              ::testing::ElementsAreArray(slow_reference.result().similarity_matrix().mean()));
  const WatchResult watch = WatchBatches(*stub_, job.name());
  ExpectGapless(watch.events);
  int entries = 0;
  for (const pb::JobEvent& e : watch.events) entries += e.has_similarity_entry() ? 1 : 0;
  EXPECT_EQ(entries, 9);
}

TEST_F(SimilarityTest, AStoredMatrixRanksTheLibraryForThePrior) {
  // A decoy: its task's goal is next to Omega's, its table is Pi2's (far).
  // Goal distance alone ranks it first; the measured matrix does not.
  ImportOfficeLibrary(*stub_);
  ImportOffice(*stub_, "decoy", 12, 14, ConvergedOfficePolicy(2));
  const pb::Job matrix = RunToEnd(*stub_, SimilaritySpec(100, 5, 9));
  ASSERT_EQ(matrix.state(), pb::JOB_STATE_SUCCEEDED) << matrix.error().message();
  const pb::SimilarityMatrix& m = matrix.result().similarity_matrix();
  ASSERT_EQ(m.policies(0), "policies/decoy");

  // K_s = 4 < 5 policies: the library does not fit, so the prior ranks, and
  // its budget (m = max(1, K_s / 25)) is one candidate.
  pb::JobSpec spec = OfficeSpec(12, 15);
  spec.mutable_total_trials()->set_value(200);
  spec.mutable_selection_trials()->set_value(4);
  spec.set_skip_library(true);
  const pb::Job by_distance = RunToEnd(*stub_, spec);
  ASSERT_EQ(by_distance.state(), pb::JOB_STATE_SUCCEEDED) << by_distance.error().message();
  ASSERT_EQ(by_distance.spec().candidate_policies_size(), 1);
  EXPECT_EQ(by_distance.spec().candidate_policies(0), "policies/decoy");

  spec.set_prior_similarity_job(matrix.name());
  const pb::Job by_matrix = RunToEnd(*stub_, spec);
  ASSERT_EQ(by_matrix.state(), pb::JOB_STATE_SUCCEEDED) << by_matrix.error().message();
  // The matrix has no task (12, 15): the column of the nearest one, the
  // decoy's own (12, 14), an estimate; its best row is the candidate.
  int best = 0;
  for (int i = 1; i < m.policies_size(); ++i) {
    if (At(m, i, 0) > At(m, best, 0)) best = i;
  }
  ASSERT_NE(m.policies(best), "policies/decoy");
  ASSERT_EQ(by_matrix.spec().candidate_policies_size(), 1);
  EXPECT_EQ(by_matrix.spec().candidate_policies(0), m.policies(best));
  const pb::LibraryPrior& prior = by_matrix.spec().prior();
  ASSERT_EQ(prior.considered_size(), 1);
  EXPECT_DOUBLE_EQ(prior.considered(0).stored_similarity().value(), At(m, best, 0));
  EXPECT_THAT(prior.considered(0).reason(), HasSubstr("stored similarity"));
  EXPECT_THAT(prior.summary(), HasSubstr(matrix.name()));
  EXPECT_THAT(prior.summary(), HasSubstr("estimate"));

  // Bad names: malformed, unknown, not a similarity job.
  spec.set_prior_similarity_job("jobs/x");
  ExpectInvalid(spec, "spec.prior_similarity_job");
  spec.set_prior_similarity_job("jobs/999");
  ExpectInvalid(spec, "spec.prior_similarity_job");
  spec.set_prior_similarity_job(by_distance.name());
  ExpectInvalid(spec, "spec.prior_similarity_job");
}

TEST_F(SimilarityTest, LatestPicksTheNewestSucceededMatrixWithALibraryPolicy) {
  ImportOfficeLibrary(*stub_);
  ImportOffice(*stub_, "decoy", 12, 14, ConvergedOfficePolicy(2));
  pb::JobSpec spec = OfficeSpec(12, 15);
  spec.mutable_total_trials()->set_value(200);
  spec.mutable_selection_trials()->set_value(4);
  spec.set_skip_library(true);
  spec.set_prior_similarity_job("latest");
  {
    // None yet.
    const grpc::Status none = TrySubmit(*stub_, spec);
    EXPECT_EQ(none.error_code(), grpc::StatusCode::FAILED_PRECONDITION);
    EXPECT_THAT(none.error_message(), HasSubstr("spec.prior_similarity_job"));
  }
  const pb::Job older = RunToEnd(*stub_, SimilaritySpec(50, 2, 9));
  ASSERT_EQ(older.state(), pb::JOB_STATE_SUCCEEDED) << older.error().message();
  pb::JobSpec newer_spec = SimilaritySpec(50, 2, 10);
  newer_spec.add_candidate_policies("policies/decoy");
  newer_spec.add_candidate_policies("policies/omega4");
  const pb::Job newer = RunToEnd(*stub_, newer_spec);
  ASSERT_EQ(newer.state(), pb::JOB_STATE_SUCCEEDED) << newer.error().message();
  // The newest of all holds only a policy deleted since: it is skipped.
  ImportOffice(*stub_, "gone", 3, 3, ConvergedOfficePolicy(3));
  pb::JobSpec gone_spec = SimilaritySpec(50, 2, 11);
  gone_spec.add_candidate_policies("policies/gone");
  const pb::Job gone = RunToEnd(*stub_, gone_spec);
  ASSERT_EQ(gone.state(), pb::JOB_STATE_SUCCEEDED) << gone.error().message();
  {
    grpc::ClientContext context;
    pb::DeletePolicyRequest request;
    request.set_name("policies/gone");
    google::protobuf::Empty empty;
    ASSERT_TRUE(stub_->DeletePolicy(&context, request, &empty).ok());
  }

  const pb::Job job = RunToEnd(*stub_, spec);
  ASSERT_EQ(job.state(), pb::JOB_STATE_SUCCEEDED) << job.error().message();
  // The spec names the job it resolved to, so it can be run again as is.
  EXPECT_EQ(job.spec().prior_similarity_job(), newer.name());
  const pb::SimilarityMatrix& m = newer.result().similarity_matrix();
  ASSERT_EQ(m.policies(0), "policies/decoy");
  const int best = At(m, 1, 0) > At(m, 0, 0) ? 1 : 0;  // In the decoy's column (nearest task).
  ASSERT_EQ(job.spec().candidate_policies_size(), 1);
  EXPECT_EQ(job.spec().candidate_policies(0), m.policies(best));
  const pb::LibraryPrior& prior = job.spec().prior();
  ASSERT_EQ(prior.considered_size(), 1);
  EXPECT_DOUBLE_EQ(prior.considered(0).stored_similarity().value(), At(m, best, 0));
  EXPECT_THAT(prior.summary(), HasSubstr(newer.name() + " is the latest similarity job"));
}

TEST_F(SimilarityTest, BadRequestsAreInvalidArgumentNamingTheField) {
  ImportOfficeLibrary(*stub_);
  pb::JobSpec spec = SimilaritySpec();
  spec.add_candidate_policies("policies/omega1");
  spec.add_candidate_policies("policies/nope");
  ExpectInvalid(spec, "spec.candidate_policies[1]");
  // A long unknown name is echoed bounded.
  spec = SimilaritySpec();
  spec.add_candidate_policies("policies/" + std::string(5000, 'a'));
  const grpc::Status long_name = TrySubmit(*stub_, spec);
  EXPECT_EQ(long_name.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_LT(long_name.error_message().size(), 300u);

  // Mixed domains.
  {
    const grpc::Status created = CreateDomain(*stub_, "tiny", OpenMap(6, 4));
    ASSERT_TRUE(created.ok()) << created.error_message();
    pb::ImportPolicyRequest import;
    import.set_policy_id("tiny1");
    pb::Policy* p = import.mutable_policy();
    p->set_domain("domains/tiny");
    *p->mutable_task() = TaskAt(1, 1);
    p->mutable_q_table()->set_num_states(24);
    for (int i = 0; i < 96; ++i) p->mutable_q_table()->add_values(0);
    pb::Policy imported;
    const grpc::Status s = ImportStream(*stub_, {import}, &imported);
    ASSERT_TRUE(s.ok()) << s.error_message();
  }
  spec = SimilaritySpec();
  spec.add_candidate_policies("policies/omega1");
  spec.add_candidate_policies("policies/tiny1");
  ExpectInvalid(spec, "spec.candidate_policies[1]");
  spec = SimilaritySpec();
  spec.add_candidate_policies("policies/omega1");
  spec.add_candidate_policies("policies/omega1");
  ExpectInvalid(spec, "spec.candidate_policies[1]");

  spec = SimilaritySpec(0);
  ExpectInvalid(spec, "spec.similarity.trials");
  spec = SimilaritySpec(100, 0);
  ExpectInvalid(spec, "spec.similarity.runs");
  spec = SimilaritySpec(100'000, 1000);  // 16 x 10^8 trials in all.
  ExpectInvalid(spec, "spec.similarity.trials");
  // Fields only a task job reads.
  spec = SimilaritySpec();
  spec.mutable_total_trials()->set_value(100);
  ExpectInvalid(spec, "spec.total_trials");
  spec = SimilaritySpec();
  spec.set_method(pb::REUSE_METHOD_PRQ);
  ExpectInvalid(spec, "spec.method");
  spec = SimilaritySpec();
  spec.mutable_psi()->set_value(2);
  ExpectInvalid(spec, "spec.psi");

  // The defaults a similarity job gets.
  pb::JobSpec defaults;
  defaults.set_domain("domains/office");
  defaults.mutable_similarity();
  const pb::Job job = Submit(*stub_, defaults);
  EXPECT_EQ(job.spec().similarity().trials().value(), 100);
  EXPECT_EQ(job.spec().similarity().runs().value(), 10);
  EXPECT_TRUE(job.spec().has_seed());
  EXPECT_EQ(job.spec().candidate_policies_size(), 4);
}

class SimilarityLimitTest : public SimilarityTest {
 protected:
  SimilarityLimitTest() : SimilarityTest({"--max_similarity_policies=3"}) {}
};

TEST_F(SimilarityLimitTest, TooManyPoliciesAreInvalidArgument) {
  ImportOfficeLibrary(*stub_);
  // All four of the domain, by default: more than 3.
  const grpc::Status all = TrySubmit(*stub_, SimilaritySpec());
  EXPECT_EQ(all.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_THAT(all.error_message(), HasSubstr("spec.candidate_policies"));
  EXPECT_THAT(all.error_message(), HasSubstr("--max_similarity_policies"));
  pb::JobSpec spec = SimilaritySpec();
  for (int i = 1; i <= 4; ++i) spec.add_candidate_policies("policies/omega" + std::to_string(i));
  ExpectInvalid(spec, "spec.candidate_policies");
  spec.mutable_candidate_policies()->RemoveLast();
  const pb::Job job = RunToEnd(*stub_, spec);
  EXPECT_EQ(job.state(), pb::JOB_STATE_SUCCEEDED) << job.error().message();
}

}  // namespace
}  // namespace policy_reuse::testing
