// The store's job transitions in-process: leases that go stale can never
// write, the lifecycle table guards every transition, one process per file.
#include <sqlite3.h>

#include <filesystem>
#include <string>
#include <vector>

#include "common/policy_codec.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "server/events.h"
#include "server/job_lifecycle.h"
#include "server/store.h"
#include "tests/service/store_test_util.h"

namespace policy_reuse::server {
namespace {

using ::policy_reuse::testing::InsertJob;
using ::policy_reuse::testing::ProgressEvent;
using ::policy_reuse::testing::QueuedJob;
using ::testing::HasSubstr;

class StoreLifecycleTest : public ::testing::Test {
 protected:
  void SetUp() override {
    std::string tmpl = (std::filesystem::temp_directory_path() / "prstore-XXXXXX").string();
    dir_ = mkdtemp(tmpl.data());
    auto store = Store::Open(dir_ + "/library.db");
    ASSERT_TRUE(store.ok()) << store.status();
    store_ = *std::move(store);
  }
  void TearDown() override {
    store_.reset();
    std::filesystem::remove_all(dir_);
  }

  int64_t Insert() { return InsertJob(*store_); }

  std::string dir_;
  std::unique_ptr<Store> store_;
};

TEST_F(StoreLifecycleTest, ASecondOpenOfTheSameFileIsRefused) {
  auto second = Store::Open(dir_ + "/library.db");
  ASSERT_FALSE(second.ok());
  EXPECT_EQ(second.status().code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_THAT(std::string(second.status().message()), HasSubstr("in use by another prserver"));
  // Released with the store.
  store_.reset();
  EXPECT_TRUE(Store::Open(dir_ + "/library.db").ok());
}

TEST_F(StoreLifecycleTest, AStaleRunCanNeverWrite) {
  const int64_t id = Insert();
  auto first = store_->ClaimJob(id, "a");
  ASSERT_TRUE(first.ok()) << first.status();
  EXPECT_EQ(first->lease.generation, 1);
  EXPECT_EQ(first->last_sequence, 2);  // QUEUED, then RUNNING.
  // The job is re-queued and claimed again by another run.
  ASSERT_TRUE(store_->InterruptRunningJobs().ok());
  auto second = store_->ClaimJob(id, "b");
  ASSERT_TRUE(second.ok()) << second.status();
  EXPECT_EQ(second->lease.generation, 2);
  EXPECT_EQ(second->job.restarts(), 1);

  EXPECT_TRUE(absl::IsAborted(
      store_->RecordProgress(first->job, first->lease, {ProgressEvent(3)}).status()));
  ASSERT_TRUE(store_->RecordProgress(second->job, second->lease, {ProgressEvent(3)}).ok());
  pb::Job done = second->job;
  done.set_state(pb::JOB_STATE_SUCCEEDED);
  pb::JobEvent end = StateEvent(pb::JOB_STATE_SUCCEEDED, "");
  end.set_sequence(4);
  ASSERT_TRUE(store_->FinishJob(done, second->lease, {end}).ok());
  // The stale run's end changes nothing: the job stays SUCCEEDED.
  pb::Job stale = first->job;
  stale.set_state(pb::JOB_STATE_FAILED);
  EXPECT_FALSE(store_->FinishJob(stale, first->lease, {}).ok());
  EXPECT_FALSE(store_->FinishJob(done, second->lease, {}).ok());  // Not RUNNING any more.
  auto stored = store_->GetJob(id);
  ASSERT_TRUE(stored.ok());
  EXPECT_EQ(stored->state(), pb::JOB_STATE_SUCCEEDED);
  EXPECT_EQ(*store_->LastSequence(id), 4);
}

TEST_F(StoreLifecycleTest, ARequestedCancelCannotEndSucceeded) {
  const int64_t id = Insert();
  auto run = store_->ClaimJob(id, "a");
  ASSERT_TRUE(run.ok());
  ASSERT_TRUE(store_->RequestCancel(id).ok());
  auto progress = store_->RecordProgress(run->job, run->lease, {});
  ASSERT_TRUE(progress.ok());
  EXPECT_TRUE(*progress);  // The runner is told.
  pb::Job done = run->job;
  done.set_state(pb::JOB_STATE_SUCCEEDED);
  EXPECT_TRUE(absl::IsCancelled(store_->FinishJob(done, run->lease, {})));
  done.set_state(pb::JOB_STATE_CANCELLED);
  EXPECT_TRUE(store_->FinishJob(done, run->lease, {}).ok());
  EXPECT_TRUE(absl::IsFailedPrecondition(store_->RequestCancel(id)));
}

TEST_F(StoreLifecycleTest, QueuedCancelAndClaimRaceHasOneWinner) {
  const int64_t id = Insert();
  ASSERT_TRUE(store_->CancelQueuedJob(id).ok());
  EXPECT_TRUE(absl::IsFailedPrecondition(store_->ClaimJob(id, "a").status()));
  const int64_t other = Insert();
  ASSERT_TRUE(store_->ClaimJob(other, "a").ok());
  EXPECT_TRUE(absl::IsFailedPrecondition(store_->CancelQueuedJob(other).status()));
}

TEST_F(StoreLifecycleTest, AnyEndOfACancelledJobIsCancelled) {
  const int64_t id = Insert();
  auto run = store_->ClaimJob(id, "a");
  ASSERT_TRUE(run.ok());
  ASSERT_TRUE(store_->RequestCancel(id).ok());
  pb::Job failed = run->job;
  failed.set_state(pb::JOB_STATE_FAILED);
  EXPECT_TRUE(absl::IsCancelled(store_->FinishJob(failed, run->lease, {})));
}

TEST_F(StoreLifecycleTest, ACancelRequestedBeforeAStopEndsTheJobAtRecovery) {
  const int64_t id = Insert();
  ASSERT_TRUE(store_->ClaimJob(id, "a").ok());
  ASSERT_TRUE(store_->RequestCancel(id).ok());
  auto requeued = store_->InterruptRunningJobs();
  ASSERT_TRUE(requeued.ok());
  EXPECT_TRUE(requeued->empty());
  auto job = store_->GetJob(id);
  ASSERT_TRUE(job.ok());
  EXPECT_EQ(job->state(), pb::JOB_STATE_CANCELLED);
  auto events = store_->ReadEvents(id, 0, 10);
  ASSERT_TRUE(events.ok());
  EXPECT_EQ(events->back().state_change().state(), pb::JOB_STATE_CANCELLED);
  EXPECT_EQ(events->back().sequence(), job->last_sequence());
}

TEST_F(StoreLifecycleTest, AFinishedJobNoLongerHoldsItsPolicyId) {
  Store::NewJob in = QueuedJob(/*skip_library=*/false);
  in.job.mutable_spec()->set_policy_id("kept");
  bool existed = false;
  auto inserted = store_->InsertJob(in, &existed);
  ASSERT_TRUE(inserted.ok()) << inserted.status();
  const int64_t id = std::stoll(inserted->name().substr(5));
  auto run = store_->ClaimJob(id, "a");
  ASSERT_TRUE(run.ok());
  pb::Policy policy;
  policy.set_name("policies/kept");
  policy.set_domain("domains/office");
  const std::string table = "not really a table, but bytes";
  pb::Job done = run->job;
  done.set_state(pb::JOB_STATE_SUCCEEDED);
  ASSERT_TRUE(store_->FinishJob(done, run->lease, {}, &policy, &table).ok());
  ASSERT_TRUE(store_->DeletePolicy("kept").ok());
  // The id is free again once its policy is gone.
  EXPECT_TRUE(store_->InsertPolicy(policy, table).ok());
}

TEST_F(StoreLifecycleTest, TheStoreComputesThePolicyChecksumFromTheBytes) {
  // Found by the job_spec fuzzer: a caller's stale checksum made the
  // policy's table unreadable.
  pb::Policy policy;
  policy.set_name("policies/sum");
  policy.set_domain("domains/office");
  policy.set_checksum(12345);
  const std::string table = EncodeQTableBinary(QTable(4));
  ASSERT_TRUE(store_->InsertPolicy(policy, table).ok());
  EXPECT_TRUE(store_->GetPolicyTable("sum").ok());
  EXPECT_EQ(store_->GetPolicy("sum")->checksum(), QTableChecksum(table));
}

// A schema-1 database (as the previous release wrote it) with a queued job
// whose policy would be "job-1" and an imported policy already named so.
TEST(StoreMigrationTest, QueuedJobsOfASchemaOneDatabaseGetAFreeReservedPolicyId) {
  std::string tmpl = (std::filesystem::temp_directory_path() / "prmigrate-XXXXXX").string();
  const std::string dir = mkdtemp(tmpl.data());
  const std::string path = dir + "/old.db";
  pb::Job job;
  job.set_name("jobs/1");
  job.set_state(pb::JOB_STATE_QUEUED);
  job.mutable_spec()->set_domain("domains/office");
  job.mutable_spec()->add_candidate_policies("policies/job-1");
  pb::Policy policy;
  policy.set_name("policies/job-1");
  std::vector<pb::JobEvent> old_events(2);
  old_events[0].set_job("jobs/1");
  old_events[0].set_sequence(1);
  old_events[0].mutable_state_change()->set_state(pb::JOB_STATE_QUEUED);
  old_events[0].mutable_time()->set_seconds(1700000000);
  old_events[1].set_job("jobs/1");
  old_events[1].set_sequence(2);
  old_events[1].mutable_trial()->set_trial(1);
  old_events[1].mutable_trial()->set_gain(0.25);
  old_events[1].mutable_trial()->set_average_gain(0.25);
  old_events[1].mutable_time()->set_seconds(1700000001);
  {
    sqlite3* db = nullptr;
    ASSERT_EQ(sqlite3_open(path.c_str(), &db), SQLITE_OK);
    const char* v1 =
        "CREATE TABLE domains(id TEXT PRIMARY KEY, builtin INTEGER NOT NULL, data BLOB NOT NULL);"
        "CREATE TABLE policies(id TEXT PRIMARY KEY, domain_id TEXT NOT NULL REFERENCES "
        "domains(id), goals_key TEXT NOT NULL, labels TEXT NOT NULL, meta BLOB NOT NULL, q_table "
        "BLOB NOT NULL, checksum INTEGER NOT NULL);"
        "CREATE INDEX policies_by_domain ON policies(domain_id, id);"
        "CREATE TABLE jobs(id INTEGER PRIMARY KEY AUTOINCREMENT, state INTEGER NOT NULL, "
        "domain_id TEXT NOT NULL REFERENCES domains(id), request_id TEXT UNIQUE, data BLOB NOT "
        "NULL);"
        "CREATE INDEX jobs_by_state ON jobs(state, id);"
        "CREATE TABLE job_events(job_id INTEGER NOT NULL REFERENCES jobs(id) ON DELETE CASCADE, "
        "seq INTEGER NOT NULL, data BLOB NOT NULL, PRIMARY KEY(job_id, seq)) WITHOUT ROWID;"
        "PRAGMA user_version = 1;";
    ASSERT_EQ(sqlite3_exec(db, v1, nullptr, nullptr, nullptr), SQLITE_OK);
    sqlite3_stmt* stmt = nullptr;
    sqlite3_prepare_v2(db,
                       "INSERT INTO policies VALUES('job-1', 'office', '3,3', '{}', ?, x'00', 0);",
                       -1, &stmt, nullptr);
    const std::string meta = policy.SerializeAsString();
    sqlite3_bind_blob(stmt, 1, meta.data(), static_cast<int>(meta.size()), SQLITE_TRANSIENT);
    ASSERT_EQ(sqlite3_step(stmt), SQLITE_DONE);
    sqlite3_finalize(stmt);
    sqlite3_prepare_v2(db, "INSERT INTO jobs(id, state, domain_id, data) VALUES(1, 1, 'office', ?)",
                       -1, &stmt, nullptr);
    const std::string data = job.SerializeAsString();
    sqlite3_bind_blob(stmt, 1, data.data(), static_cast<int>(data.size()), SQLITE_TRANSIENT);
    ASSERT_EQ(sqlite3_step(stmt), SQLITE_DONE);
    sqlite3_finalize(stmt);
    // Its events, a row each as schema 1 and 2 stored them.
    for (const pb::JobEvent& e : old_events) {
      sqlite3_prepare_v2(db, "INSERT INTO job_events(job_id, seq, data) VALUES(1, ?, ?)", -1, &stmt,
                         nullptr);
      const std::string bytes = e.SerializeAsString();
      sqlite3_bind_int64(stmt, 1, e.sequence());
      sqlite3_bind_blob(stmt, 2, bytes.data(), static_cast<int>(bytes.size()), SQLITE_TRANSIENT);
      ASSERT_EQ(sqlite3_step(stmt), SQLITE_DONE);
      sqlite3_finalize(stmt);
    }
    sqlite3_close(db);
  }
  {
    auto store = Store::Open(path);
    ASSERT_TRUE(store.ok()) << store.status();
    // Schema 3 keeps the old rows, one event each, readable as before.
    auto events = (*store)->ReadEvents(1, 0, 10);
    ASSERT_TRUE(events.ok()) << events.status();
    ASSERT_EQ(events->size(), old_events.size());
    for (size_t i = 0; i < old_events.size(); ++i) {
      EXPECT_EQ((*events)[i].SerializeAsString(), old_events[i].SerializeAsString()) << i;
    }
    auto tail = (*store)->ReadEvents(1, 1, 10);
    ASSERT_TRUE(tail.ok());
    ASSERT_EQ(tail->size(), 1u);
    EXPECT_EQ((*tail)[0].trial().trial(), 1);
    EXPECT_EQ((*store)->LastSequence(1).value_or(0), 2);
    auto migrated = (*store)->GetJob(1);
    ASSERT_TRUE(migrated.ok());
    EXPECT_EQ(migrated->spec().policy_id(), "job-1-1");
    // Reserved: an import cannot take it, and the job's candidate is held.
    EXPECT_TRUE(absl::IsFailedPrecondition((*store)->DeletePolicy("job-1")));
  }
  std::filesystem::remove_all(dir);
}

TEST(JobLifecycleTest, TheTableAllowsOnlyItsTransitions) {
  EXPECT_TRUE(
      CheckTransition(JobTransition::kClaim, pb::JOB_STATE_QUEUED, pb::JOB_STATE_RUNNING, "jobs/1")
          .ok());
  EXPECT_FALSE(CheckTransition(JobTransition::kClaim, pb::JOB_STATE_SUCCEEDED,
                               pb::JOB_STATE_RUNNING, "jobs/1")
                   .ok());
  EXPECT_FALSE(CheckTransition(JobTransition::kFinish, pb::JOB_STATE_QUEUED,
                               pb::JOB_STATE_SUCCEEDED, "jobs/1")
                   .ok());
  EXPECT_FALSE(
      CheckTransition(JobTransition::kFinish, pb::JOB_STATE_RUNNING, pb::JOB_STATE_QUEUED, "jobs/1")
          .ok());
  EXPECT_TRUE(CheckTransition(JobTransition::kInterrupt, pb::JOB_STATE_RUNNING,
                              pb::JOB_STATE_QUEUED, "jobs/1")
                  .ok());
  EXPECT_EQ(FromStatesSql(JobTransition::kDataLoss), "(1, 2)");
  for (int t = 0; t <= static_cast<int>(JobTransition::kReleaseLease); ++t) {
    EXPECT_EQ(static_cast<int>(RuleOf(static_cast<JobTransition>(t)).transition), t)
        << "the table is in JobTransition's order";
  }
  for (pb::JobState terminal :
       {pb::JOB_STATE_SUCCEEDED, pb::JOB_STATE_FAILED, pb::JOB_STATE_CANCELLED}) {
    for (int t = 0; t <= static_cast<int>(JobTransition::kReleaseLease); ++t) {
      for (int to = 1; to <= 5; ++to) {
        EXPECT_FALSE(CheckTransition(static_cast<JobTransition>(t), terminal,
                                     static_cast<pb::JobState>(to), "jobs/1")
                         .ok())
            << "no transition leaves a terminal state";
      }
    }
  }
}

}  // namespace
}  // namespace policy_reuse::server
