// The store contract (server/store.h), every test against both backends:
// a real SQLite file and a real PostgreSQL database (a fresh one per test,
// on the private cluster of pg_cluster.sh). What one backend does, the
// other must do the same way: the same states, the same error codes, the
// same events, the same pages.
#include <sqlite3.h>

#include <atomic>
#include <filesystem>
#include <map>
#include <pqxx/pqxx>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include "absl/strings/str_cat.h"
#include "common/policy_codec.h"
#include "common/q_table.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "server/event_batch.h"
#include "server/events.h"
#include "server/job_lifecycle.h"
#include "server/names.h"
#include "server/postgres_store.h"
#include "server/store.h"
#include "server/validation.h"
#include "tests/postgres/pg_test_cluster.h"
#include "tests/service/store_test_util.h"

namespace policy_reuse::server {
namespace {

using ::policy_reuse::testing::InsertJob;
using ::policy_reuse::testing::PgDatabase;
using ::policy_reuse::testing::ProgressEvent;
using ::policy_reuse::testing::QueuedJob;
using ::testing::HasSubstr;

enum class Backend { kSqlite, kPostgres };

pb::Domain SmallDomain(const std::string& id) {
  pb::Domain d;
  d.set_name("domains/" + id);
  d.set_map_text("#####\n#...#\n#####\n");
  d.set_width(5);
  d.set_height(3);
  return d;
}

std::string BackendName(const ::testing::TestParamInfo<Backend>& info) {
  return info.param == Backend::kSqlite ? "Sqlite" : "Postgres";
}

class StoreContractTest : public ::testing::TestWithParam<Backend> {
 protected:
  void SetUp() override {
    if (GetParam() == Backend::kPostgres) {
      PR_REQUIRE_POSTGRES(cluster);
      cluster_ = cluster;
      pg_ = PgDatabase::Create(cluster);
      db_ = pg_->uri();
    } else {
      std::string tmpl = (std::filesystem::temp_directory_path() / "prcontract-XXXXXX").string();
      dir_ = mkdtemp(tmpl.data());
      db_ = dir_ + "/library.db";
    }
    Reopen();
  }
  void TearDown() override {
    store_.reset();
    other_.reset();
    other_pg_.reset();
    pg_.reset();
    if (!dir_.empty()) std::filesystem::remove_all(dir_);
  }

  void Reopen() {
    store_.reset();
    auto store = Store::Open(db_);
    ASSERT_TRUE(store.ok()) << store.status();
    store_ = *std::move(store);
  }

  bool postgres() const { return GetParam() == Backend::kPostgres; }

  // SQL run on the database beside the store, in the backend's dialect.
  void Raw(const std::string& sqlite_sql, const std::string& postgres_sql) {
    if (postgres()) {
      pg_->Exec(postgres_sql);
      return;
    }
    sqlite3* db = nullptr;
    ASSERT_EQ(sqlite3_open(db_.c_str(), &db), SQLITE_OK);
    sqlite3_busy_timeout(db, 10000);
    char* error = nullptr;
    const int rc = sqlite3_exec(db, sqlite_sql.c_str(), nullptr, nullptr, &error);
    EXPECT_EQ(rc, SQLITE_OK) << (error ? error : "");
    sqlite3_free(error);
    sqlite3_close(db);
  }
  void Raw(const std::string& sql) { Raw(sql, sql); }

  int64_t Insert(Store::NewJob job = QueuedJob()) { return InsertJob(*store_, std::move(job)); }

  static pb::Policy PolicyOf(const std::string& id, int x, int y,
                             const std::map<std::string, std::string>& labels = {}) {
    pb::Policy p;
    p.set_name("policies/" + id);
    p.set_domain("domains/office");
    pb::Cell* goal = p.mutable_task()->add_goals();
    goal->set_x(x);
    goal->set_y(y);
    for (const auto& [k, v] : labels) (*p.mutable_labels())[k] = v;
    return p;
  }

  static std::string Table(double fill) {
    QTable q(16);
    for (size_t i = 0; i < q.values().size(); ++i) q.mutable_values()[i] = fill + 0.001 * i;
    return EncodeQTableBinary(q);
  }

  static pb::Domain DomainOf(const std::string& id) { return SmallDomain(id); }

  pb::Job Ended(const Store::ClaimedJob& run, pb::JobState state) {
    pb::Job done = run.job;
    done.set_state(state);
    return done;
  }

  // A second, empty store of the same backend, as other_.
  void OpenOther() {
    std::string db = dir_ + "/other.db";
    if (postgres()) {
      other_pg_ = PgDatabase::Create(cluster_);
      db = other_pg_->uri();
    }
    auto other = Store::Open(db);
    ASSERT_TRUE(other.ok()) << other.status();
    other_ = *std::move(other);
  }

  std::string dir_;
  std::string cluster_;
  std::unique_ptr<PgDatabase> pg_;
  std::string db_;
  std::unique_ptr<Store> store_;
  std::unique_ptr<PgDatabase> other_pg_;
  std::unique_ptr<Store> other_;
};

INSTANTIATE_TEST_SUITE_P(Backends, StoreContractTest,
                         ::testing::Values(Backend::kSqlite, Backend::kPostgres), BackendName);

// --- Domains ---

TEST_P(StoreContractTest, DomainsAreCreatedListedInByteOrderAndDeletedOnlyWhenUnused) {
  auto office = store_->GetDomain("office");
  ASSERT_TRUE(office.ok()) << office.status();
  EXPECT_TRUE(office->builtin());
  for (const char* id : {"b", "B", "a-1", "_z", "a"}) {
    ASSERT_TRUE(store_->CreateDomain(DomainOf(id)).ok()) << id;
  }
  const absl::Status again = store_->CreateDomain(DomainOf("a"));
  EXPECT_TRUE(absl::IsAlreadyExists(again)) << again;
  EXPECT_THAT(std::string(again.message()), HasSubstr("domains/a already exists"));

  std::vector<std::string> names;
  std::string after;
  int pages = 0;
  do {
    auto page = store_->ListDomains(2, after);
    ASSERT_TRUE(page.ok()) << page.status();
    for (const auto& d : page->items) names.push_back(d.name());
    after = page->next_key;
    ++pages;
  } while (!after.empty());
  // Byte order, as SQLite compares text (uppercase before '_' before
  // lowercase), whatever the PostgreSQL database's collation.
  EXPECT_THAT(names, ::testing::ElementsAre("domains/B", "domains/_z", "domains/a", "domains/a-1",
                                            "domains/b", "domains/office"));
  EXPECT_EQ(pages, 3);

  EXPECT_TRUE(absl::IsFailedPrecondition(store_->DeleteDomain("office")));
  EXPECT_TRUE(absl::IsNotFound(store_->DeleteDomain("nope")));
  EXPECT_TRUE(absl::IsNotFound(store_->GetDomain("nope").status()));
  pb::Policy p = PolicyOf("in-b", 1, 1);
  p.set_domain("domains/b");
  ASSERT_TRUE(store_->InsertPolicy(p, Table(0)).ok());
  const absl::Status used = store_->DeleteDomain("b");
  EXPECT_TRUE(absl::IsFailedPrecondition(used)) << used;
  EXPECT_THAT(std::string(used.message()), HasSubstr("is used by 1 policies"));
  ASSERT_TRUE(store_->DeleteDomain("a").ok());
  EXPECT_TRUE(absl::IsNotFound(store_->GetDomain("a").status()));
}

// --- Policies ---

TEST_P(StoreContractTest, PoliciesKeepTheirBytesAndTheStoreComputesTheChecksum) {
  pb::Policy p = PolicyOf("p1", 3, 4, {{"team", "nav"}});
  p.set_checksum(12345);  // A caller's checksum is not trusted.
  const std::string table = Table(0.5);
  ASSERT_TRUE(store_->InsertPolicy(p, table).ok());
  auto stored = store_->GetPolicy("p1");
  ASSERT_TRUE(stored.ok()) << stored.status();
  EXPECT_EQ(stored->checksum(), QTableChecksum(table));
  EXPECT_EQ(stored->labels().at("team"), "nav");
  auto bytes = store_->GetPolicyTable("p1");
  ASSERT_TRUE(bytes.ok()) << bytes.status();
  EXPECT_EQ(*bytes, table);

  EXPECT_TRUE(absl::IsAlreadyExists(store_->InsertPolicy(p, table)));
  EXPECT_TRUE(absl::IsInvalidArgument(store_->InsertPolicy(PolicyOf("job-7", 1, 1), table)));
  EXPECT_TRUE(absl::IsNotFound(store_->GetPolicy("p2").status()));
  EXPECT_TRUE(absl::IsNotFound(store_->GetPolicyTable("p2").status()));

  // A table whose stored checksum no longer matches is DATA_LOSS.
  Raw("UPDATE policies SET checksum = checksum + 1 WHERE id = 'p1'");
  const auto damaged = store_->GetPolicyTable("p1");
  EXPECT_TRUE(absl::IsDataLoss(damaged.status())) << damaged.status();
  EXPECT_TRUE(absl::IsNotFound(store_->DeletePolicy("p2")));
  ASSERT_TRUE(store_->DeletePolicy("p1").ok());
  EXPECT_TRUE(absl::IsNotFound(store_->GetPolicy("p1").status()));
}

TEST_P(StoreContractTest, PolicyListsFilterByDomainGoalsAndLabelsAndPage) {
  ASSERT_TRUE(store_->CreateDomain(DomainOf("maze")).ok());
  ASSERT_TRUE(store_->InsertPolicy(PolicyOf("a", 1, 2, {{"team", "nav"}}), Table(1)).ok());
  ASSERT_TRUE(
      store_->InsertPolicy(PolicyOf("b", 1, 2, {{"team", "nav"}, {"v", "2"}}), Table(2)).ok());
  ASSERT_TRUE(store_->InsertPolicy(PolicyOf("c", 5, 5, {{"team", "ops"}}), Table(3)).ok());
  pb::Policy in_maze = PolicyOf("d", 1, 2, {{"team", "nav"}});
  in_maze.set_domain("domains/maze");
  ASSERT_TRUE(store_->InsertPolicy(in_maze, Table(4)).ok());

  const auto ids = [&](const PolicyFilter& filter) {
    std::vector<std::string> out;
    std::string after;
    do {
      auto page = store_->ListPolicies(filter, 1, after);
      EXPECT_TRUE(page.ok()) << page.status();
      if (!page.ok()) break;
      for (const auto& p : page->items) out.push_back(p.name());
      after = page->next_key;
    } while (!after.empty());
    return out;
  };
  // Every field named: PolicyFilter has no default member initializers, so
  // leaving one out draws g++'s -Wmissing-field-initializers.
  EXPECT_THAT(ids({}),
              ::testing::ElementsAre("policies/a", "policies/b", "policies/c", "policies/d"));
  EXPECT_THAT(ids({.domain_id = "office", .goals_key = "", .labels = {}}),
              ::testing::ElementsAre("policies/a", "policies/b", "policies/c"));
  pb::Task goal;
  goal.add_goals()->set_x(1);
  goal.mutable_goals(0)->set_y(2);
  EXPECT_THAT(ids({.domain_id = "", .goals_key = GoalsKey(goal), .labels = {}}),
              ::testing::ElementsAre("policies/a", "policies/b", "policies/d"));
  EXPECT_THAT(ids({.domain_id = "office", .goals_key = "", .labels = {{"team", "nav"}}}),
              ::testing::ElementsAre("policies/a", "policies/b"));
  EXPECT_THAT(ids({.domain_id = "", .goals_key = "", .labels = {{"team", "nav"}, {"v", "2"}}}),
              ::testing::ElementsAre("policies/b"));
  EXPECT_TRUE(ids({.domain_id = "", .goals_key = "", .labels = {{"team", "none"}}}).empty());
  auto of_office = store_->PolicyIdsOfDomain("office");
  ASSERT_TRUE(of_office.ok());
  EXPECT_THAT(*of_office, ::testing::ElementsAre("a", "b", "c"));
}

TEST_P(StoreContractTest, FindPoliciesAnswersEachIdInTheOrderAsked) {
  ASSERT_TRUE(store_->InsertPolicy(PolicyOf("a", 1, 2, {{"team", "nav"}}), Table(1)).ok());
  ASSERT_TRUE(store_->InsertPolicy(PolicyOf("b", 3, 4), Table(2)).ok());
  // Out of id order, one missing, one asked twice.
  auto found = store_->FindPolicies({"b", "gone", "a", "b"});
  ASSERT_TRUE(found.ok()) << found.status();
  ASSERT_EQ(found->size(), 4u);
  ASSERT_TRUE((*found)[0].has_value());
  EXPECT_EQ((*found)[0]->name(), "policies/b");
  EXPECT_EQ((*found)[0]->checksum(), QTableChecksum(Table(2)));
  EXPECT_FALSE((*found)[1].has_value());
  ASSERT_TRUE((*found)[2].has_value());
  EXPECT_EQ((*found)[2]->labels().at("team"), "nav");
  ASSERT_TRUE((*found)[3].has_value());
  EXPECT_EQ((*found)[3]->name(), "policies/b");
  auto none = store_->FindPolicies({});
  ASSERT_TRUE(none.ok()) << none.status();
  EXPECT_TRUE(none->empty());
  // As many as a job may name.
  std::vector<std::string> many;
  for (int i = 0; i < kMaxJobCandidates - 1; ++i) many.push_back(absl::StrCat("p", i));
  many.push_back("a");
  auto all = store_->FindPolicies(many);
  ASSERT_TRUE(all.ok()) << all.status();
  ASSERT_EQ(all->size(), many.size());
  EXPECT_FALSE(all->front().has_value());
  EXPECT_TRUE(all->back().has_value());

  // Metadata that does not parse is DATA_LOSS, naming the policy.
  Raw("UPDATE policies SET meta = X'FFFF' WHERE id = 'a'",
      "UPDATE policies SET meta = '\\xffff'::bytea WHERE id = 'a'");
  auto damaged = store_->FindPolicies({"b", "a"});
  EXPECT_TRUE(absl::IsDataLoss(damaged.status())) << damaged.status();
  EXPECT_THAT(std::string(damaged.status().message()), ::testing::HasSubstr("policies/a"));
}

// --- Submission ---

TEST_P(StoreContractTest, SubmissionReservesThePolicyIdAndIsIdempotentByRequestId) {
  Store::NewJob first = QueuedJob(/*skip_library=*/false);
  first.request_id = "req-1";
  first.request_fingerprint = "spec A";
  bool existed = true;
  auto job = store_->InsertJob(first, &existed);
  ASSERT_TRUE(job.ok()) << job.status();
  EXPECT_FALSE(existed);
  EXPECT_EQ(job->name(), "jobs/1");
  EXPECT_EQ(job->spec().policy_id(), "job-1");
  EXPECT_EQ(job->last_sequence(), 1);

  // A retry gets the same job; another request with the id is refused.
  auto retry = store_->InsertJob(first, &existed);
  ASSERT_TRUE(retry.ok()) << retry.status();
  EXPECT_TRUE(existed);
  EXPECT_EQ(retry->name(), "jobs/1");
  auto found = store_->FindJobByRequestId("req-1", "spec A");
  ASSERT_TRUE(found.ok()) << found.status();
  EXPECT_EQ(found->name(), "jobs/1");
  Store::NewJob other = first;
  other.request_fingerprint = "spec B";
  EXPECT_TRUE(absl::IsInvalidArgument(store_->InsertJob(other, &existed).status()));
  EXPECT_TRUE(absl::IsInvalidArgument(store_->FindJobByRequestId("req-1", "spec B").status()));
  EXPECT_TRUE(absl::IsNotFound(store_->FindJobByRequestId("req-2", "spec A").status()));

  // The reserved default id can be neither imported nor taken explicitly.
  const absl::Status taken = store_->InsertPolicy(PolicyOf("job-1", 1, 1), Table(0));
  EXPECT_TRUE(absl::IsInvalidArgument(taken)) << taken;
  Store::NewJob named = QueuedJob(/*skip_library=*/false);
  named.job.mutable_spec()->set_policy_id("mine");
  auto second = store_->InsertJob(named, &existed);
  ASSERT_TRUE(second.ok()) << second.status();
  EXPECT_EQ(second->name(), "jobs/2");
  EXPECT_TRUE(absl::IsAlreadyExists(store_->InsertPolicy(PolicyOf("mine", 1, 1), Table(0))));
  EXPECT_TRUE(absl::IsAlreadyExists(store_->InsertJob(named, &existed).status()));
  ASSERT_TRUE(store_->InsertPolicy(PolicyOf("library", 1, 1), Table(0)).ok());
  named.job.mutable_spec()->set_policy_id("library");
  EXPECT_TRUE(absl::IsAlreadyExists(store_->InsertJob(named, &existed).status()));
  named.job.mutable_spec()->set_policy_id("job-9");
  EXPECT_TRUE(absl::IsInvalidArgument(store_->InsertJob(named, &existed).status()));

  // A vanished candidate is NOT_FOUND naming the field, and uses no id.
  Store::NewJob with_candidate = QueuedJob();
  with_candidate.job.mutable_spec()->add_candidate_policies("policies/library");
  with_candidate.job.mutable_spec()->add_candidate_policies("policies/gone");
  const auto missing = store_->InsertJob(with_candidate, &existed);
  EXPECT_TRUE(absl::IsNotFound(missing.status())) << missing.status();
  EXPECT_THAT(std::string(missing.status().message()), HasSubstr("spec.candidate_policies[1]"));
  with_candidate.job.mutable_spec()->mutable_candidate_policies()->RemoveLast();
  auto third = store_->InsertJob(with_candidate, &existed);
  ASSERT_TRUE(third.ok()) << third.status();
  EXPECT_EQ(third->name(), "jobs/3");
  // A candidate of a queued job cannot be deleted.
  const absl::Status held = store_->DeletePolicy("library");
  EXPECT_TRUE(absl::IsFailedPrecondition(held)) << held;
  EXPECT_THAT(std::string(held.message()), HasSubstr("jobs/3"));
  ASSERT_TRUE(store_->CancelQueuedJob(3).ok());
  EXPECT_TRUE(store_->DeletePolicy("library").ok());
}

TEST_P(StoreContractTest, ConcurrentRetriesOfOneRequestMakeOneJob) {
  constexpr int kThreads = 8;
  std::vector<std::thread> threads;
  std::vector<std::string> names(kThreads);
  std::atomic<int> created{0};
  threads.reserve(kThreads);
  for (int t = 0; t < kThreads; ++t) {
    threads.emplace_back([&, t] {
      Store::NewJob job = QueuedJob(/*skip_library=*/false);
      job.request_id = "same";
      job.request_fingerprint = "spec";
      bool existed = false;
      auto inserted = store_->InsertJob(job, &existed);
      EXPECT_TRUE(inserted.ok()) << inserted.status();
      if (!inserted.ok()) return;
      names[t] = inserted->name();
      if (!existed) ++created;
    });
  }
  for (auto& t : threads) t.join();
  EXPECT_EQ(created.load(), 1);
  for (const auto& n : names) EXPECT_EQ(n, "jobs/1");
  auto all = store_->JobIdsInState(pb::JOB_STATE_QUEUED);
  ASSERT_TRUE(all.ok());
  EXPECT_THAT(*all, ::testing::ElementsAre(1));
}

TEST_P(StoreContractTest, AnImportAndASubmissionRacingForOneIdHaveOneWinner) {
  for (int round = 0; round < 10; ++round) {
    const std::string id = "contested-" + std::to_string(round);
    absl::Status imported;
    absl::Status submitted;
    std::thread a([&] { imported = store_->InsertPolicy(PolicyOf(id, 1, 1), Table(0)); });
    std::thread b([&] {
      Store::NewJob job = QueuedJob(/*skip_library=*/false);
      job.job.mutable_spec()->set_policy_id(id);
      bool existed = false;
      submitted = store_->InsertJob(job, &existed).status();
    });
    a.join();
    b.join();
    EXPECT_NE(imported.ok(), submitted.ok()) << round << ": " << imported << " / " << submitted;
    EXPECT_TRUE(imported.ok() || absl::IsAlreadyExists(imported)) << imported;
    EXPECT_TRUE(submitted.ok() || absl::IsAlreadyExists(submitted)) << submitted;
  }
}

// --- The lifecycle ---

TEST_P(StoreContractTest, AStaleRunCanNeverWrite) {
  const int64_t id = Insert();
  auto first = store_->ClaimJob(id, "a");
  ASSERT_TRUE(first.ok()) << first.status();
  EXPECT_EQ(first->lease.generation, 1);
  EXPECT_EQ(first->last_sequence, 2);  // QUEUED, then RUNNING.
  EXPECT_TRUE(first->job.has_start_time());
  EXPECT_FALSE(first->checkpoint.has_value());
  EXPECT_TRUE(absl::IsFailedPrecondition(store_->ClaimJob(id, "b").status()));
  ASSERT_TRUE(store_->InterruptRunningJobs().ok());
  auto second = store_->ClaimJob(id, "b");
  ASSERT_TRUE(second.ok()) << second.status();
  EXPECT_EQ(second->lease.generation, 2);
  EXPECT_EQ(second->job.restarts(), 1);
  EXPECT_EQ(second->last_sequence, 2);  // A second claim adds no event.

  const auto stale = store_->RecordProgress(first->job, first->lease, {ProgressEvent(3)});
  EXPECT_TRUE(absl::IsAborted(stale.status())) << stale.status();
  ASSERT_TRUE(store_->RecordProgress(second->job, second->lease, {ProgressEvent(3)}).ok());
  pb::Job done = Ended(*second, pb::JOB_STATE_SUCCEEDED);
  pb::JobEvent end = StateEvent(pb::JOB_STATE_SUCCEEDED, "");
  end.set_sequence(4);
  ASSERT_TRUE(store_->FinishJob(done, second->lease, {end}).ok());
  EXPECT_TRUE(
      absl::IsAborted(store_->FinishJob(Ended(*first, pb::JOB_STATE_FAILED), first->lease, {})));
  EXPECT_TRUE(absl::IsFailedPrecondition(store_->FinishJob(done, second->lease, {})));
  auto stored = store_->GetJob(id);
  ASSERT_TRUE(stored.ok());
  EXPECT_EQ(stored->state(), pb::JOB_STATE_SUCCEEDED);
  EXPECT_EQ(*store_->LastSequence(id), 4);
  EXPECT_TRUE(absl::IsNotFound(store_->ClaimJob(99, "a").status()));
}

TEST_P(StoreContractTest, ProgressStoresEventBatchesAndTheCheckpointTogether) {
  const int64_t id = Insert();
  auto run = store_->ClaimJob(id, "a");
  ASSERT_TRUE(run.ok()) << run.status();
  EventBatch batch(3, 100);
  double sum = 0;
  for (int t = 1; t <= 100; ++t) {
    EventBatch::Trial trial;
    trial.phase = pb::PHASE_REUSE;
    trial.trial = t;
    trial.phase_trial = t;
    trial.total_trials = 100;
    trial.gain = 0.01 * t;
    trial.gain_sum_before = sum;
    sum += trial.gain;
    trial.steps = t;
    trial.reached_goal = t % 2 == 0;
    trial.time_micros = 1700000000000000 + t;
    batch.AppendTrial(trial);
  }
  pb::Job job = run->job;
  job.set_last_sequence(batch.last_sequence());
  const std::string checkpoint = "checkpoint at 102";
  auto cancel = store_->RecordProgress(job, run->lease, batch, &checkpoint, 102);
  ASSERT_TRUE(cancel.ok()) << cancel.status();
  EXPECT_FALSE(*cancel);
  EXPECT_EQ(*store_->LastSequence(id), 102);

  auto events = store_->ReadEvents(id, 0, 1000);
  ASSERT_TRUE(events.ok()) << events.status();
  ASSERT_EQ(events->size(), 102u);
  for (size_t i = 0; i < events->size(); ++i) {
    EXPECT_EQ((*events)[i].sequence(), static_cast<int64_t>(i) + 1);
    EXPECT_EQ((*events)[i].job(), JobName(id));
  }
  EXPECT_EQ((*events)[51].trial().trial(), 50);
  EXPECT_DOUBLE_EQ((*events)[51].trial().gain(), 0.5);
  // From the middle of a batch, and a bounded count.
  auto tail = store_->ReadEvents(id, 60, 5);
  ASSERT_TRUE(tail.ok());
  ASSERT_EQ(tail->size(), 5u);
  EXPECT_EQ((*tail)[0].sequence(), 61);
  EXPECT_EQ((*tail)[0].SerializeAsString(), (*events)[60].SerializeAsString());
  auto rows = store_->ReadEventBatches(id, 60, 10);
  ASSERT_TRUE(rows.ok());
  ASSERT_EQ(rows->size(), 1u);
  EXPECT_EQ((*rows)[0].first_sequence(), 3);
  EXPECT_EQ((*rows)[0].last_sequence(), 102);

  // The next claim resumes from the checkpoint.
  ASSERT_TRUE(store_->InterruptRunningJobs().ok());
  auto resumed = store_->ClaimJob(id, "b");
  ASSERT_TRUE(resumed.ok()) << resumed.status();
  ASSERT_TRUE(resumed->checkpoint.has_value());
  EXPECT_EQ(*resumed->checkpoint, checkpoint);
  EXPECT_EQ(resumed->last_sequence, 102);
  EXPECT_EQ(resumed->job.last_sequence(), 102);
  // A progress that would store an event a second time is refused as a
  // whole: nothing of it is written.
  pb::Job moved = resumed->job;
  moved.set_last_sequence(102);
  moved.mutable_progress()->set_trials_done(77);
  const auto twice = store_->RecordProgress(moved, resumed->lease, {ProgressEvent(102)});
  EXPECT_TRUE(absl::IsAlreadyExists(twice.status())) << twice.status();
  EXPECT_EQ(*store_->LastSequence(id), 102);
  EXPECT_EQ(store_->GetJob(id)->progress().trials_done(), 0);
}

TEST_P(StoreContractTest, AFinishIsOneTransactionWithItsPolicy) {
  Store::NewJob in = QueuedJob(/*skip_library=*/false);
  in.job.mutable_spec()->set_policy_id("learned");
  const int64_t id = Insert(in);
  auto run = store_->ClaimJob(id, "a");
  ASSERT_TRUE(run.ok()) << run.status();
  const std::string table = Table(0.25);
  const pb::Policy policy = PolicyOf("learned", 12, 15);
  pb::JobEvent end = StateEvent(pb::JOB_STATE_SUCCEEDED, "");
  end.set_sequence(3);
  pb::Job done = Ended(*run, pb::JOB_STATE_SUCCEEDED);
  done.set_last_sequence(3);

  // The policy cannot be stored (a row of that name appeared behind the
  // store's back): nothing of the finish is, the job stays RUNNING.
  Raw("INSERT INTO policies(id, domain_id, goals_key, labels, meta, q_table, checksum) "
      "VALUES('learned', 'office', '', '{}', x'', x'', 0)",
      "INSERT INTO policies(id, domain_id, goals_key, labels, meta, q_table, checksum) "
      "VALUES('learned', 'office', '', '{}', '', '', 0)");
  const absl::Status clash = store_->FinishJob(done, run->lease, {end}, &policy, &table);
  EXPECT_TRUE(absl::IsAlreadyExists(clash)) << clash;
  EXPECT_EQ(store_->GetJob(id)->state(), pb::JOB_STATE_RUNNING);
  EXPECT_EQ(*store_->LastSequence(id), 2);
  Raw("DELETE FROM policies WHERE id = 'learned'");

  ASSERT_TRUE(store_->FinishJob(done, run->lease, {end}, &policy, &table).ok());
  EXPECT_EQ(store_->GetJob(id)->state(), pb::JOB_STATE_SUCCEEDED);
  EXPECT_EQ(*store_->GetPolicyTable("learned"), table);
  EXPECT_EQ(*store_->LastSequence(id), 3);
  // The reservation ended with the job: the id is the policy's now, and
  // free again once the policy is deleted.
  ASSERT_TRUE(store_->DeletePolicy("learned").ok());
  EXPECT_TRUE(store_->InsertPolicy(policy, table).ok());
  // An ended job can be deleted, with its events; an active one cannot.
  const int64_t active = Insert();
  EXPECT_TRUE(absl::IsFailedPrecondition(store_->DeleteJob(active)));
  ASSERT_TRUE(store_->DeleteJob(id).ok());
  EXPECT_TRUE(absl::IsNotFound(store_->GetJob(id).status()));
  EXPECT_TRUE(store_->ReadEvents(id, 0, 10)->empty());
  EXPECT_TRUE(absl::IsNotFound(store_->DeleteJob(id)));
}

TEST_P(StoreContractTest, CancelsEndQueuedJobsAtOnceAndRunningOnesOnlyCancelled) {
  const int64_t queued = Insert();
  auto cancelled = store_->CancelQueuedJob(queued);
  ASSERT_TRUE(cancelled.ok()) << cancelled.status();
  EXPECT_EQ(cancelled->state(), pb::JOB_STATE_CANCELLED);
  EXPECT_EQ(cancelled->last_sequence(), 2);
  auto events = store_->ReadEvents(queued, 0, 10);
  ASSERT_TRUE(events.ok());
  ASSERT_EQ(events->size(), 2u);
  EXPECT_EQ(events->back().state_change().state(), pb::JOB_STATE_CANCELLED);
  EXPECT_TRUE(absl::IsFailedPrecondition(store_->CancelQueuedJob(queued).status()));
  EXPECT_TRUE(absl::IsFailedPrecondition(store_->ClaimJob(queued, "a").status()));
  EXPECT_TRUE(absl::IsFailedPrecondition(store_->RequestCancel(queued)));

  const int64_t running = Insert();
  auto run = store_->ClaimJob(running, "a");
  ASSERT_TRUE(run.ok());
  EXPECT_TRUE(absl::IsFailedPrecondition(store_->CancelQueuedJob(running).status()));
  ASSERT_TRUE(store_->RequestCancel(running).ok());
  auto told = store_->RecordProgress(run->job, run->lease, std::vector<pb::JobEvent>{});
  ASSERT_TRUE(told.ok());
  EXPECT_TRUE(*told);
  EXPECT_TRUE(
      absl::IsCancelled(store_->FinishJob(Ended(*run, pb::JOB_STATE_SUCCEEDED), run->lease, {})));
  EXPECT_TRUE(
      absl::IsCancelled(store_->FinishJob(Ended(*run, pb::JOB_STATE_FAILED), run->lease, {})));
  ASSERT_TRUE(store_->FinishJob(Ended(*run, pb::JOB_STATE_CANCELLED), run->lease, {}).ok());
  EXPECT_TRUE(absl::IsFailedPrecondition(store_->RequestCancel(running)));
  EXPECT_TRUE(absl::IsNotFound(store_->RequestCancel(99)));
  EXPECT_TRUE(absl::IsNotFound(store_->CancelQueuedJob(99).status()));
}

TEST_P(StoreContractTest, RecoveryRequeuesRunningJobsAndEndsCancelledOnes) {
  const int64_t resumed = Insert();
  const int64_t cancelled = Insert();
  const int64_t waiting = Insert();
  ASSERT_TRUE(store_->ClaimJob(resumed, "a").ok());
  ASSERT_TRUE(store_->ClaimJob(cancelled, "a").ok());
  ASSERT_TRUE(store_->RequestCancel(cancelled).ok());
  store_.reset();  // The server stops (or dies) with both running.
  Reopen();
  auto requeued = store_->InterruptRunningJobs();
  ASSERT_TRUE(requeued.ok()) << requeued.status();
  EXPECT_THAT(*requeued, ::testing::ElementsAre(resumed));
  auto job = store_->GetJob(resumed);
  EXPECT_EQ(job->state(), pb::JOB_STATE_QUEUED);
  EXPECT_EQ(job->restarts(), 1);
  auto ended = store_->GetJob(cancelled);
  EXPECT_EQ(ended->state(), pb::JOB_STATE_CANCELLED);
  auto events = store_->ReadEvents(cancelled, 0, 10);
  ASSERT_TRUE(events.ok());
  EXPECT_EQ(events->back().state_change().state(), pb::JOB_STATE_CANCELLED);
  EXPECT_EQ(events->back().sequence(), ended->last_sequence());
  EXPECT_THAT(*store_->JobIdsInState(pb::JOB_STATE_QUEUED),
              ::testing::ElementsAre(resumed, waiting));
}

TEST_P(StoreContractTest, ADamagedJobRowReadsAsFailedAndIsMarkedSoWhenClaimed) {
  const int64_t good = Insert();
  const int64_t bad = Insert();
  Raw("UPDATE jobs SET data = x'ffff01' WHERE id = " + std::to_string(bad),
      "UPDATE jobs SET data = '\\xffff01'::bytea WHERE id = " + std::to_string(bad));
  auto read = store_->GetJob(bad);
  ASSERT_TRUE(read.ok()) << read.status();
  EXPECT_EQ(read->state(), pb::JOB_STATE_FAILED);
  EXPECT_EQ(read->error().code(), static_cast<int>(absl::StatusCode::kDataLoss));
  auto page = store_->ListJobs(pb::JOB_STATE_UNSPECIFIED, 10, "");
  ASSERT_TRUE(page.ok()) << page.status();
  ASSERT_EQ(page->items.size(), 2u);
  EXPECT_EQ(page->items[0].state(), pb::JOB_STATE_QUEUED);
  EXPECT_EQ(page->items[1].state(), pb::JOB_STATE_FAILED);
  EXPECT_TRUE(absl::IsInvalidArgument(
      store_->ListJobs(pb::JOB_STATE_UNSPECIFIED, 10, "not a key").status()));

  const auto claim = store_->ClaimJob(bad, "a");
  EXPECT_TRUE(absl::IsDataLoss(claim.status())) << claim.status();
  // Marked FAILED in the store, with its terminal event; the bytes kept.
  EXPECT_THAT(*store_->JobIdsInState(pb::JOB_STATE_FAILED), ::testing::ElementsAre(bad));
  auto events = store_->ReadEvents(bad, 0, 10);
  ASSERT_TRUE(events.ok());
  ASSERT_EQ(events->size(), 2u);
  EXPECT_EQ(events->back().state_change().state(), pb::JOB_STATE_FAILED);
  EXPECT_THAT(events->back().state_change().reason(), HasSubstr("DATA_LOSS"));
  EXPECT_TRUE(store_->ClaimJob(good, "a").ok());
}

TEST_P(StoreContractTest, ClaimNextTakesTheOldestQueuedJobAndSkipsDamagedOnes) {
  auto none = store_->ClaimNextJob("a");
  ASSERT_TRUE(none.ok()) << none.status();
  EXPECT_FALSE(none->has_value());
  const int64_t first = Insert();
  const int64_t damaged = Insert();
  const int64_t third = Insert();
  Raw("UPDATE jobs SET data = x'ff' WHERE id = " + std::to_string(damaged),
      "UPDATE jobs SET data = '\\xff'::bytea WHERE id = " + std::to_string(damaged));
  std::vector<int64_t> order;
  for (int i = 0; i < 3; ++i) {
    auto next = store_->ClaimNextJob("a");
    ASSERT_TRUE(next.ok()) << next.status();
    if (!next->has_value()) break;
    EXPECT_EQ((*next)->job.state(), pb::JOB_STATE_RUNNING);
    EXPECT_EQ((*next)->lease.owner, "a");
    order.push_back(std::stoll((*next)->job.name().substr(5)));
  }
  EXPECT_THAT(order, ::testing::ElementsAre(first, third));
  EXPECT_EQ(store_->GetJob(damaged)->state(), pb::JOB_STATE_FAILED);
}

TEST_P(StoreContractTest, ConcurrentClaimersGetEveryJobExactlyOnce) {
  constexpr int kJobs = 60;
  constexpr int kClaimers = 4;
  for (int i = 0; i < kJobs; ++i) Insert();
  std::vector<std::vector<int64_t>> claimed(kClaimers);
  std::vector<std::thread> threads;
  threads.reserve(kClaimers);
  for (int c = 0; c < kClaimers; ++c) {
    threads.emplace_back([&, c] {
      const std::string owner = "claimer-" + std::to_string(c);
      for (;;) {
        auto next = store_->ClaimNextJob(owner);
        EXPECT_TRUE(next.ok()) << next.status();
        if (!next.ok() || !next->has_value()) return;
        const int64_t id = std::stoll((*next)->job.name().substr(5));
        claimed[c].push_back(id);
        // The claimer owns it: its progress is accepted.
        EXPECT_TRUE(store_->RecordProgress((*next)->job, (*next)->lease, {ProgressEvent(3)}).ok());
      }
    });
  }
  for (auto& t : threads) t.join();
  std::multiset<int64_t> all;
  for (const auto& ids : claimed) all.insert(ids.begin(), ids.end());
  EXPECT_EQ(all.size(), static_cast<size_t>(kJobs));
  for (int64_t id = 1; id <= kJobs; ++id) EXPECT_EQ(all.count(id), 1u) << id;
  EXPECT_THAT(*store_->JobIdsInState(pb::JOB_STATE_QUEUED), ::testing::IsEmpty());
}

TEST_P(StoreContractTest, TheActiveCountIsOneSnapshotWhileClaimsAndEndsMoveJobs) {
  constexpr int kJobs = 60;
  constexpr int kClaimers = 4;
  for (int i = 0; i < kJobs; ++i) Insert();
  ASSERT_EQ(*store_->CountActiveJobs(), kJobs);
  // Claimers move every job QUEUED -> RUNNING and end every third one,
  // while a reader counts: a count sees each job once (not in both states
  // across a claim) and never an ended one.
  std::atomic<int> ended{0};
  std::atomic<bool> done{false};
  std::vector<std::thread> threads;
  threads.reserve(kClaimers);
  for (int c = 0; c < kClaimers; ++c) {
    threads.emplace_back([&, c] {
      const std::string owner = "claimer-" + std::to_string(c);
      for (;;) {
        auto next = store_->ClaimNextJob(owner);
        EXPECT_TRUE(next.ok()) << next.status();
        if (!next.ok() || !next->has_value()) return;
        const int64_t id = std::stoll((*next)->job.name().substr(5));
        if (id % 3 != 0) continue;
        pb::JobEvent end = StateEvent(pb::JOB_STATE_SUCCEEDED, "");
        end.set_sequence(3);
        pb::Job finished = Ended(**next, pb::JOB_STATE_SUCCEEDED);
        finished.set_last_sequence(3);
        EXPECT_TRUE(store_->FinishJob(finished, (*next)->lease, {end}).ok());
        ended.fetch_add(1);
      }
    });
  }
  int counts = 0;
  std::thread reader([&] {
    while (!done.load()) {
      const int before = ended.load();
      auto n = store_->CountActiveJobs();
      ASSERT_TRUE(n.ok()) << n.status();
      const int after = ended.load();
      // An end counted by `after` may not be committed yet when the count
      // is read, and one committed before `before` is never counted.
      EXPECT_LE(*n, kJobs - before);
      EXPECT_GE(*n, kJobs - after - kClaimers);
      ++counts;
    }
  });
  for (auto& t : threads) t.join();
  done = true;
  reader.join();
  EXPECT_GT(counts, 0);
  EXPECT_EQ(ended.load(), kJobs / 3);
  EXPECT_EQ(*store_->CountActiveJobs(), kJobs - kJobs / 3);
}

// --- Moving a library (store_copy.h) ---

TEST_P(StoreContractTest, ACopiedJobKeepsItsIdItsRowAndItsEventRows) {
  Store::NewJob in = QueuedJob(/*skip_library=*/false);
  in.request_id = "req-copy";
  in.request_fingerprint = "spec";
  const int64_t id = Insert(in);
  auto run = store_->ClaimJob(id, "a");
  ASSERT_TRUE(run.ok()) << run.status();
  std::vector<pb::JobEvent> progress;
  for (int64_t seq = 3; seq <= 40; ++seq) progress.push_back(ProgressEvent(seq));
  pb::Job moving = run->job;
  moving.set_last_sequence(40);
  ASSERT_TRUE(store_->RecordProgress(moving, run->lease, progress).ok());
  pb::JobEvent end = StateEvent(pb::JOB_STATE_SUCCEEDED, "");
  end.set_sequence(41);
  pb::Job done = Ended(*run, pb::JOB_STATE_SUCCEEDED);
  done.set_last_sequence(41);
  const std::string table = Table(0.75);
  const pb::Policy learned = PolicyOf(DefaultPolicyId(id), 12, 15, {{"team", "nav"}});
  ASSERT_TRUE(store_->FinishJob(done, run->lease, {end}, &learned, &table).ok());

  auto record = store_->GetJobRecord(id);
  ASSERT_TRUE(record.ok()) << record.status();
  EXPECT_EQ(record->job.SerializeAsString(), store_->GetJob(id)->SerializeAsString());
  EXPECT_EQ(record->domain_id, "office");
  EXPECT_EQ(record->request_id, "req-copy");
  EXPECT_EQ(record->request_fingerprint, "spec");
  EXPECT_TRUE(record->damaged_data.empty());
  auto rows = store_->ReadEventBatches(id, 0, 100);
  ASSERT_TRUE(rows.ok()) << rows.status();
  ASSERT_EQ(rows->size(), 4u);  // Submitted, running, progress, end.
  auto policy = store_->GetPolicy(DefaultPolicyId(id));
  ASSERT_TRUE(policy.ok()) << policy.status();

  ASSERT_NO_FATAL_FAILURE(OpenOther());
  // A job's policy id ("job-{n}") is allowed here, with its metadata as is.
  ASSERT_TRUE(other_->CopyInPolicy(*policy, table).ok());
  auto copied_policy = other_->GetPolicy(DefaultPolicyId(id));
  ASSERT_TRUE(copied_policy.ok()) << copied_policy.status();
  EXPECT_EQ(copied_policy->checksum(), QTableChecksum(table));
  EXPECT_EQ(copied_policy->labels().at("team"), "nav");
  EXPECT_EQ(copied_policy->task().SerializeAsString(), policy->task().SerializeAsString());
  EXPECT_EQ(*other_->GetPolicyTable(DefaultPolicyId(id)), table);
  EXPECT_TRUE(absl::IsAlreadyExists(other_->CopyInPolicy(*policy, table)));
  pb::Policy lying = *policy;
  lying.set_name("policies/lying");
  lying.set_checksum(policy->checksum() + 1);
  const absl::Status bad_checksum = other_->CopyInPolicy(lying, table);
  EXPECT_TRUE(absl::IsDataLoss(bad_checksum)) << bad_checksum;
  EXPECT_TRUE(absl::IsNotFound(other_->GetPolicy("lying").status()));
  pb::Policy elsewhere = *policy;
  elsewhere.set_name("policies/elsewhere");
  elsewhere.set_domain("domains/nowhere");
  EXPECT_TRUE(absl::IsNotFound(other_->CopyInPolicy(elsewhere, table)));

  ASSERT_TRUE(other_->CopyInJob(*record, *rows).ok());
  auto back = other_->GetJobRecord(id);
  ASSERT_TRUE(back.ok()) << back.status();
  EXPECT_EQ(back->job.SerializeAsString(), record->job.SerializeAsString());
  EXPECT_EQ(back->request_id, record->request_id);
  EXPECT_EQ(back->request_fingerprint, record->request_fingerprint);
  auto back_rows = other_->ReadEventBatches(id, 0, 100);
  ASSERT_TRUE(back_rows.ok()) << back_rows.status();
  ASSERT_EQ(back_rows->size(), rows->size());
  for (size_t i = 0; i < rows->size(); ++i) {
    EXPECT_EQ((*back_rows)[i].first_sequence(), (*rows)[i].first_sequence());
    EXPECT_EQ((*back_rows)[i].Encode(), (*rows)[i].Encode()) << i;
  }
  EXPECT_EQ(*other_->LastSequence(id), 41);
  // The request_id came along: a retry of the submission finds the job.
  auto retried = other_->FindJobByRequestId("req-copy", "spec");
  ASSERT_TRUE(retried.ok()) << retried.status();
  EXPECT_EQ(retried->name(), JobName(id));
  // Ids go on after the copied one.
  std::swap(store_, other_);
  EXPECT_EQ(Insert(), id + 1);
  std::swap(store_, other_);

  EXPECT_TRUE(absl::IsAlreadyExists(other_->CopyInJob(*record, *rows)));
  Store::JobRecord taken = *record;
  taken.job.set_name(JobName(id + 5));
  EXPECT_TRUE(absl::IsAlreadyExists(other_->CopyInJob(taken, *rows)));  // The request_id.
  taken.request_id.clear();
  Store::JobRecord nowhere = taken;
  nowhere.domain_id = "nowhere";
  EXPECT_TRUE(absl::IsNotFound(other_->CopyInJob(nowhere, *rows)));
  std::vector<EventBatch> gap = *rows;
  gap.erase(gap.begin() + 1);
  EXPECT_TRUE(absl::IsInvalidArgument(other_->CopyInJob(taken, gap)));
  Store::JobRecord queued = taken;
  queued.job.set_state(pb::JOB_STATE_QUEUED);
  EXPECT_TRUE(absl::IsInvalidArgument(other_->CopyInJob(queued, *rows)));
  // An id the store gave before, to a job since deleted, is not given again.
  Store::JobRecord reused = taken;
  reused.job.set_name(JobName(id + 1));
  ASSERT_TRUE(other_->CancelQueuedJob(id + 1).ok());
  ASSERT_TRUE(other_->DeleteJob(id + 1).ok());
  EXPECT_TRUE(absl::IsFailedPrecondition(other_->CopyInJob(reused, *rows)));
  EXPECT_TRUE(other_->CopyInJob(taken, *rows).ok());
  EXPECT_TRUE(absl::IsNotFound(other_->GetJobRecord(id + 1).status()));
  // A fingerprint without a request_id (PostgreSQL keeps one for every
  // submission) comes back as it went in.
  auto fingerprinted = other_->GetJobRecord(id + 5);
  ASSERT_TRUE(fingerprinted.ok()) << fingerprinted.status();
  EXPECT_EQ(fingerprinted->request_id, "");
  EXPECT_EQ(fingerprinted->request_fingerprint, "spec");
}

TEST_P(StoreContractTest, TheRecordOfADamagedJobRowIsDataLoss) {
  const int64_t id = Insert();
  Raw("UPDATE jobs SET data = x'ffff01' WHERE id = " + std::to_string(id),
      "UPDATE jobs SET data = '\\xffff01'::bytea WHERE id = " + std::to_string(id));
  const auto record = store_->GetJobRecord(id);
  EXPECT_TRUE(absl::IsDataLoss(record.status())) << record.status();
  EXPECT_THAT(std::string(record.status().message()), HasSubstr(JobName(id)));
  EXPECT_EQ(store_->GetJob(id)->state(), pb::JOB_STATE_FAILED);  // The stand-in.
  EXPECT_TRUE(absl::IsNotFound(store_->GetJobRecord(id + 1).status()));
  // Once marked FAILED, the row is the stand-in and the bytes are kept.
  ASSERT_TRUE(absl::IsDataLoss(store_->ClaimJob(id, "a").status()));
  const auto marked = store_->GetJobRecord(id);
  ASSERT_TRUE(marked.ok()) << marked.status();
  EXPECT_EQ(marked->job.state(), pb::JOB_STATE_FAILED);
  EXPECT_EQ(marked->damaged_data, std::string("\xff\xff\x01"));
}

// --- Opening ---

TEST_P(StoreContractTest, EverythingSurvivesAReopen) {
  ASSERT_TRUE(store_->CreateDomain(DomainOf("kept")).ok());
  ASSERT_TRUE(store_->InsertPolicy(PolicyOf("kept", 2, 2), Table(7)).ok());
  const int64_t id = Insert();
  Reopen();
  EXPECT_TRUE(store_->GetDomain("kept").ok());
  EXPECT_EQ(*store_->GetPolicyTable("kept"), Table(7));
  EXPECT_EQ(store_->GetJob(id)->state(), pb::JOB_STATE_QUEUED);
  EXPECT_EQ(Insert(), id + 1);  // Ids go on; none is reused.
}

TEST_P(StoreContractTest, ASecondServerIsRefusedBySqliteAndSharesPostgres) {
  auto second = Store::Open(db_);
  if (postgres()) {
    // Replicas: both open, and each sees the other's writes.
    ASSERT_TRUE(second.ok()) << second.status();
    EXPECT_TRUE(store_->shared());
    const int64_t id = Insert();
    EXPECT_EQ((*second)->GetJob(id)->state(), pb::JOB_STATE_QUEUED);
    return;
  }
  EXPECT_FALSE(store_->shared());
  ASSERT_FALSE(second.ok());
  EXPECT_EQ(second.status().code(), absl::StatusCode::kFailedPrecondition) << second.status();
  EXPECT_THAT(std::string(second.status().message()), HasSubstr("in use by another prserver"));
  store_.reset();  // Released with the store.
  EXPECT_TRUE(Store::Open(db_).ok());
}

TEST_P(StoreContractTest, OnlyTheOwnerRenewsOrReleasesALeaseAndHearsOfACancel) {
  const int64_t id = Insert();
  auto run = store_->ClaimJob(id, "a");
  ASSERT_TRUE(run.ok()) << run.status();
  auto renewed = store_->RenewLease(id, run->lease);
  ASSERT_TRUE(renewed.ok()) << renewed.status();
  EXPECT_FALSE(*renewed);
  ASSERT_TRUE(store_->RequestCancel(id).ok());
  EXPECT_TRUE(*store_->RenewLease(id, run->lease));  // A cancel was requested.
  EXPECT_TRUE(absl::IsAborted(store_->RenewLease(id, {"b", run->lease.generation}).status()));
  EXPECT_TRUE(absl::IsAborted(store_->RenewLease(id, {"a", run->lease.generation + 1}).status()));
  EXPECT_TRUE(absl::IsAborted(store_->ReleaseLease(id, {"b", run->lease.generation})));
  EXPECT_TRUE(store_->ReleaseLease(id, run->lease).ok());
  EXPECT_TRUE(absl::IsNotFound(store_->RenewLease(99, run->lease).status()));
  if (!postgres()) {
    // One server's leases do not expire: no one else can claim the job.
    auto next = store_->ClaimNextJob("b");
    ASSERT_TRUE(next.ok());
    EXPECT_FALSE(next->has_value());
    EXPECT_TRUE(
        absl::IsUnimplemented(store_->AwaitJobChanges(absl::ZeroDuration(), nullptr).status()));
  }
  pb::Job cancelled = Ended(*run, pb::JOB_STATE_CANCELLED);
  pb::JobEvent end = StateEvent(pb::JOB_STATE_CANCELLED, "");
  end.set_sequence(3);
  ASSERT_TRUE(store_->FinishJob(cancelled, run->lease, {end}).ok());
  // The job ended: its run is stale.
  EXPECT_TRUE(absl::IsAborted(store_->RenewLease(id, run->lease).status()));
}

TEST_P(StoreContractTest, ASchemaNewerThanTheBinaryIsRefused) {
  store_.reset();
  Raw("PRAGMA user_version = 99", "UPDATE schema_version SET version = 99");
  auto opened = Store::Open(db_);
  ASSERT_FALSE(opened.ok());
  EXPECT_EQ(opened.status().code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_THAT(std::string(opened.status().message()), HasSubstr("has schema version 99"));
  EXPECT_THAT(std::string(opened.status().message()), HasSubstr("Upgrade prserver"));
}

// --- Replicas (PostgreSQL) ---

// Two stores on one database, as two replicas have; the second one's
// leases last `lease`.
class ReplicaStoreTest : public ::testing::Test {
 protected:
  void SetUp() override {
    PR_REQUIRE_POSTGRES(cluster);
    pg_ = PgDatabase::Create(cluster);
  }
  std::unique_ptr<Store> OpenReplica(absl::Duration lease) {
    StoreOptions options;
    options.lease = lease;
    auto store = Store::Open(pg_->uri(), options);
    EXPECT_TRUE(store.ok()) << store.status();
    return store.ok() ? *std::move(store) : nullptr;
  }
  static pb::Job Ended(pb::Job job, pb::JobState state) {
    job.set_state(state);
    return job;
  }

  std::unique_ptr<PgDatabase> pg_;
};

TEST_F(ReplicaStoreTest, AnExpiredLeaseIsReclaimedFromItsCheckpointAndTheStaleOwnerCannotWrite) {
  // Replica a's leases expire at once; b's hold for an hour.
  auto a = OpenReplica(absl::ZeroDuration());
  auto b = OpenReplica(absl::Hours(1));
  ASSERT_TRUE(a && b);
  const int64_t id = InsertJob(*a);
  auto first = a->ClaimJob(id, "a");
  ASSERT_TRUE(first.ok()) << first.status();
  const std::string checkpoint = "checkpoint at 3";
  ASSERT_TRUE(a->RecordProgress(first->job, first->lease, {ProgressEvent(3)}, &checkpoint, 3).ok());

  auto taken = b->ClaimNextJob("b");
  ASSERT_TRUE(taken.ok()) << taken.status();
  ASSERT_TRUE(taken->has_value()) << "the expired lease was not reclaimed";
  EXPECT_EQ((*taken)->lease.owner, "b");
  EXPECT_EQ((*taken)->lease.generation, first->lease.generation + 1);
  EXPECT_EQ((*taken)->job.restarts(), 1);
  EXPECT_EQ((*taken)->last_sequence, 3);
  EXPECT_EQ((*taken)->checkpoint, checkpoint);

  // The stale owner can write nothing, renew nothing.
  EXPECT_TRUE(
      absl::IsAborted(a->RecordProgress(first->job, first->lease, {ProgressEvent(4)}).status()));
  EXPECT_TRUE(absl::IsAborted(a->RenewLease(id, first->lease).status()));
  EXPECT_TRUE(
      absl::IsAborted(a->FinishJob(Ended(first->job, pb::JOB_STATE_SUCCEEDED), first->lease, {})));
  EXPECT_EQ(*b->LastSequence(id), 3);

  // b's lease holds: a finds nothing to claim until b releases it.
  auto none = a->ClaimNextJob("a");
  ASSERT_TRUE(none.ok());
  EXPECT_FALSE(none->has_value());
  ASSERT_TRUE(b->ReleaseLease(id, (*taken)->lease).ok());
  auto again = a->ClaimNextJob("a");
  ASSERT_TRUE(again.ok() && again->has_value());
  EXPECT_EQ((*again)->job.restarts(), 2);
  EXPECT_TRUE(absl::IsAborted(b->RenewLease(id, (*taken)->lease).status()));
}

TEST_F(ReplicaStoreTest, AnExpiredJobWhoseCancelWasRequestedEndsCancelledInsteadOfResuming) {
  auto a = OpenReplica(absl::ZeroDuration());
  ASSERT_TRUE(a);
  const int64_t cancelled = InsertJob(*a);
  const int64_t next = InsertJob(*a);
  auto run = a->ClaimJob(cancelled, "a");
  ASSERT_TRUE(run.ok());
  ASSERT_TRUE(a->RequestCancel(cancelled).ok());
  auto taken = a->ClaimNextJob("b");
  ASSERT_TRUE(taken.ok() && taken->has_value());
  EXPECT_EQ((*taken)->job.name(), JobName(next));
  const pb::Job ended = *a->GetJob(cancelled);
  EXPECT_EQ(ended.state(), pb::JOB_STATE_CANCELLED);
  auto events = a->ReadEvents(cancelled, 0, 10);
  ASSERT_TRUE(events.ok());
  ASSERT_EQ(events->size(), 3u);
  EXPECT_EQ(events->back().state_change().state(), pb::JOB_STATE_CANCELLED);
}

TEST_F(ReplicaStoreTest, EveryReplicaHearsOfEveryCommittedChangeInOrder) {
  auto a = OpenReplica(absl::Hours(1));
  auto b = OpenReplica(absl::Hours(1));
  ASSERT_TRUE(a && b);
  bool missed = false;
  ASSERT_TRUE(b->AwaitJobChanges(absl::ZeroDuration(), &missed).ok());
  EXPECT_TRUE(missed) << "the first call cannot know what came before it";
  const int64_t id = InsertJob(*a);
  auto run = a->ClaimJob(id, "a");
  ASSERT_TRUE(run.ok());
  ASSERT_TRUE(a->RecordProgress(run->job, run->lease, {ProgressEvent(3), ProgressEvent(4)}).ok());
  ASSERT_TRUE(a->RequestCancel(id).ok());
  pb::JobEvent end = StateEvent(pb::JOB_STATE_CANCELLED, "");
  end.set_sequence(5);
  ASSERT_TRUE(a->FinishJob(Ended(run->job, pb::JOB_STATE_CANCELLED), run->lease, {end}).ok());

  std::vector<JobChange> heard;
  const absl::Time deadline = absl::Now() + absl::Seconds(10);
  while (heard.size() < 5 && absl::Now() < deadline) {
    auto changes = b->AwaitJobChanges(absl::Seconds(1), &missed);
    ASSERT_TRUE(changes.ok()) << changes.status();
    EXPECT_FALSE(missed);
    heard.insert(heard.end(), changes->begin(), changes->end());
  }
  ASSERT_EQ(heard.size(), 5u);
  const std::vector<std::pair<pb::JobState, int64_t>> expected = {{pb::JOB_STATE_QUEUED, 1},
                                                                  {pb::JOB_STATE_RUNNING, 2},
                                                                  {pb::JOB_STATE_RUNNING, 4},
                                                                  {pb::JOB_STATE_RUNNING, 4},
                                                                  {pb::JOB_STATE_CANCELLED, 5}};
  for (size_t i = 0; i < heard.size(); ++i) {
    EXPECT_EQ(heard[i].job_id, id);
    EXPECT_EQ(heard[i].state, expected[i].first) << i;
    EXPECT_EQ(heard[i].last_sequence, expected[i].second) << i;
    EXPECT_EQ(heard[i].owner, i == 0 ? "" : "a") << i;
    EXPECT_EQ(heard[i].cancel_requested, i >= 3) << i;
  }
  // A changeless wait ends empty after its timeout.
  auto quiet = b->AwaitJobChanges(absl::Milliseconds(50), &missed);
  ASSERT_TRUE(quiet.ok());
  EXPECT_TRUE(quiet->empty());
}

// A database of schema 1, the one-server PostgreSQL store (its server held
// an advisory lock; no leases), with a job RUNNING in it: the upgrade to
// schema 2 waits until no such server runs, and then the job resumes at
// the first claim (its server is gone), not a lease later.
TEST_F(ReplicaStoreTest, ASchemaOneRunningJobResumesAtOnceAndTheUpgradeWaitsForItsServer) {
  int64_t id = 0;
  {
    auto old = OpenReplica(absl::Hours(1));
    ASSERT_TRUE(old);
    id = InsertJob(*old);
    auto run = old->ClaimJob(id, "schema-1 server");
    ASSERT_TRUE(run.ok()) << run.status();
    const std::string checkpoint = "checkpoint at 3";
    ASSERT_TRUE(old->RecordProgress(run->job, run->lease, {ProgressEvent(3)}, &checkpoint, 3).ok());
  }
  // Back to schema 1, whose only difference is the lease's expiry.
  pg_->Exec("ALTER TABLE jobs DROP COLUMN lease_expires; UPDATE schema_version SET version = 1");
  {
    // A server of schema 1 still runs: its lock, in a session of its own.
    pqxx::connection old_server(pg_->uri());
    pqxx::nontransaction lock(old_server);
    lock.exec0("SET application_name = 'prserver old-host:4242'");
    lock.exec("SELECT pg_advisory_lock((x'70727376'::bigint << 32) | 1)");
    StoreOptions options;
    auto refused = Store::Open(pg_->uri(), options);
    ASSERT_FALSE(refused.ok());
    EXPECT_EQ(refused.status().code(), absl::StatusCode::kFailedPrecondition);
    EXPECT_THAT(std::string(refused.status().message()),
                HasSubstr("is in use by a prserver of schema 1 (prserver old-host:4242, "
                          "PostgreSQL backend pid "));
    EXPECT_EQ(pg_->Query("SELECT version FROM schema_version"), "1") << "nothing was migrated";
  }
  // It stopped (its session and lock are gone): the upgrade goes through,
  // and the job it left RUNNING is claimed at once, from its checkpoint.
  auto b = OpenReplica(absl::Hours(1));
  ASSERT_TRUE(b);
  EXPECT_EQ(pg_->Query("SELECT version FROM schema_version"), "2");
  auto taken = b->ClaimNextJob("b");
  ASSERT_TRUE(taken.ok()) << taken.status();
  ASSERT_TRUE(taken->has_value()) << "the job of the stopped schema-1 server waits";
  EXPECT_EQ((*taken)->job.name(), JobName(id));
  EXPECT_EQ((*taken)->job.restarts(), 1);
  EXPECT_EQ((*taken)->checkpoint, "checkpoint at 3");
  EXPECT_EQ((*taken)->last_sequence, 3);
}

// --- PostgreSQL only ---

class PostgresStoreTest : public ::testing::Test {
 protected:
  void SetUp() override {
    PR_REQUIRE_POSTGRES(cluster);
    cluster_ = cluster;
    pg_ = PgDatabase::Create(cluster);
  }
  std::string cluster_;
  std::unique_ptr<PgDatabase> pg_;
};

TEST_F(PostgresStoreTest, APasswordInTheUriIsRefused) {
  const std::string with_password = "postgresql://prtest:secret@" + cluster_.substr(20) + "/x";
  auto opened = Store::Open(with_password);
  ASSERT_FALSE(opened.ok());
  EXPECT_TRUE(absl::IsInvalidArgument(opened.status())) << opened.status();
  EXPECT_THAT(std::string(opened.status().message()), HasSubstr("PGPASSFILE"));
  EXPECT_THAT(std::string(opened.status().message()), ::testing::Not(HasSubstr("secret")));
  EXPECT_TRUE(absl::IsInvalidArgument(Store::Open(pg_->uri() + "?password=secret").status()));
}

TEST_F(PostgresStoreTest, AnUnreachableDatabaseIsUnavailableNamingIt) {
  // A port nothing listens on: the cluster's, plus one, is free or not
  // PostgreSQL's; a closed loopback port answers at once.
  const std::string uri = "postgresql://prtest@127.0.0.1:1/nowhere";
  auto opened = Store::Open(uri);
  ASSERT_FALSE(opened.ok());
  EXPECT_TRUE(absl::IsUnavailable(opened.status())) << opened.status();
  EXPECT_THAT(std::string(opened.status().message()),
              HasSubstr("cannot connect to PostgreSQL at postgresql://prtest@127.0.0.1:1/nowhere"));
  // A database that does not exist on a reachable server.
  auto missing = Store::Open(cluster_ + "/no_such_database");
  ASSERT_FALSE(missing.ok());
  EXPECT_TRUE(absl::IsUnavailable(missing.status())) << missing.status();
  EXPECT_THAT(std::string(missing.status().message()), HasSubstr("no_such_database"));
}

TEST_F(PostgresStoreTest, ADatabaseOfSomethingElseIsRefused) {
  pg_->Exec("CREATE TABLE jobs(id INTEGER)");
  auto opened = Store::Open(pg_->uri());
  ASSERT_FALSE(opened.ok());
  EXPECT_TRUE(absl::IsFailedPrecondition(opened.status())) << opened.status();
  EXPECT_THAT(std::string(opened.status().message()), HasSubstr("not a prserver database"));
}

TEST_F(PostgresStoreTest, TheStoreReconnectsWhenItsSessionsAreKilled) {
  auto store = Store::Open(pg_->uri());
  ASSERT_TRUE(store.ok()) << store.status();
  ASSERT_TRUE((*store)->CreateDomain(SmallDomain("before")).ok());
  // Every session of the store ends, as in a database restart.
  EXPECT_EQ(pg_->Query("SELECT COUNT(*) FROM (SELECT pg_terminate_backend(pid) FROM "
                       "pg_stat_activity WHERE datname = current_database() AND pid <> "
                       "pg_backend_pid()) AS killed"),
            "1");  // The pool's one.
  EXPECT_TRUE((*store)->CreateDomain(SmallDomain("after")).ok());
  EXPECT_TRUE((*store)->GetDomain("before").ok());
  EXPECT_EQ(pg_->Query("SELECT version FROM schema_version"),
            std::to_string(kPostgresSchemaVersion));
}

}  // namespace
}  // namespace policy_reuse::server
