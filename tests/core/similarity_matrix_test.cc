// The similarity matrix (similarity_matrix.h) on the office domain: the
// structure of shared/domains/README.md (Pi4 and Pi1 close to Omega, Pi2
// and Pi3 far), asymmetry, the diagonal, and thread-count invariance.
#include "common/similarity_matrix.h"

#include <vector>

#include "common/converged_policy.h"
#include "common/office.h"
#include "gtest/gtest.h"
#include "tests/core/office_library.h"

namespace policy_reuse {
namespace {

class SimilarityMatrixTest : public ::testing::Test {
 protected:
  void SetUp() override {
    tasks_ = {OfficeTaskOmega()};
    for (const Task& t : OfficePastTasks()) tasks_.push_back(t);
    omega_policy_ = LearnConvergedPolicy(testing::OmegaEnvironment(), 999);
    policies_ = {&omega_policy_};
    for (const QTable* q : testing::OfficeCandidates()) policies_.push_back(q);
  }
  std::vector<Task> tasks_;
  QTable omega_policy_;
  std::vector<const QTable*> policies_;
};

TEST_F(SimilarityMatrixTest, ShowsTheOfficeStructure) {
  SimilarityMatrixConfig config;
  config.runs = 10;
  config.threads = 2;
  auto m = ComputeSimilarityMatrix(OfficeMap(), tasks_, policies_, config);
  ASSERT_TRUE(m.ok()) << m.status();
  ASSERT_EQ(m->num_policies, 5);
  ASSERT_EQ(m->num_tasks, 5);
  // Column Omega: Pi4 (row 4) and Pi1 (row 1) well above Pi2 and Pi3.
  for (const int near : {1, 4}) {
    for (const int far : {2, 3}) {
      EXPECT_GT(m->at(near, 0), m->at(far, 0) + 0.05) << near << " vs " << far;
    }
  }
  // The diagonal is the largest entry of each column.
  for (int j = 0; j < 5; ++j) {
    for (int i = 0; i < 5; ++i) {
      if (i != j) {
        EXPECT_GT(m->at(j, j), m->at(i, j)) << "column " << j << " row " << i;
      }
    }
    EXPECT_GT(m->stddev_at(j, j), 0.0);
  }
  // Asymmetric: Pi1 is worth more to Omega than Pi_Omega is to Omega_1
  // (routes to (18, 14) pass through Omega's room, not the other way).
  bool asymmetric = false;
  for (int i = 0; i < 5; ++i) {
    for (int j = 0; j < i; ++j) {
      const double gap = m->at(i, j) - m->at(j, i);
      const double noise = 3 * (m->stddev_at(i, j) + m->stddev_at(j, i)) / std::sqrt(10.0);
      if (std::abs(gap) > noise && std::abs(gap) > 0.02) asymmetric = true;
    }
  }
  EXPECT_TRUE(asymmetric);
  const std::vector<double> column = m->Column(0);
  EXPECT_EQ(column[4], m->at(4, 0));
}

TEST_F(SimilarityMatrixTest, SameSeedSameMatrixOnAnyThreadsAndErrors) {
  SimilarityMatrixConfig config;
  config.runs = 3;
  config.trials = 20;
  config.threads = 1;
  auto one = ComputeSimilarityMatrix(OfficeMap(), tasks_, policies_, config);
  config.threads = 3;
  auto three = ComputeSimilarityMatrix(OfficeMap(), tasks_, policies_, config);
  ASSERT_TRUE(one.ok() && three.ok());
  EXPECT_EQ(one->mean, three->mean);
  EXPECT_EQ(one->stddev, three->stddev);
  config.runs = 0;
  EXPECT_FALSE(ComputeSimilarityMatrix(OfficeMap(), tasks_, policies_, config).ok());
  config.runs = 1;
  QTable small(3);
  EXPECT_FALSE(ComputeSimilarityMatrix(OfficeMap(), tasks_, {&small}, config).ok());
  EXPECT_FALSE(
      ComputeSimilarityMatrix(OfficeMap(), {Task{"wall", {{0, 0}}}}, policies_, config).ok());
}

TEST_F(SimilarityMatrixTest, AnEntryAtATimeGivesTheSameNumbers) {
  SimilarityMatrixConfig config;
  config.runs = 3;
  config.trials = 20;
  config.threads = 2;
  auto whole = ComputeSimilarityMatrix(OfficeMap(), tasks_, policies_, config);
  ASSERT_TRUE(whole.ok()) << whole.status();
  config.threads = 1;
  auto run = SimilarityMatrixRun::Create(OfficeMap(), tasks_, policies_, config);
  ASSERT_TRUE(run.ok()) << run.status();
  ASSERT_EQ(run->num_entries(), 25);
  // In reverse order, to show that no entry depends on another.
  for (int k = run->num_entries() - 1; k >= 0; --k) {
    const SimilarityCell cell = run->Entry(k);
    EXPECT_EQ(cell.mean, whole->mean[k]) << k;
    EXPECT_EQ(cell.stddev, whole->stddev[k]) << k;
  }
  config.trials = 0;
  EXPECT_FALSE(SimilarityMatrixRun::Create(OfficeMap(), tasks_, policies_, config).ok());
}

}  // namespace
}  // namespace policy_reuse
