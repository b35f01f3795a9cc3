// CopyStore (server/store_copy.h) between real stores: SQLite files and
// PostgreSQL databases of the test cluster, in every direction. What is
// copied reads back the same from the destination; a destination that
// holds data, a damaged source row, an item that differs and an active job
// each stop the copy before it writes anything, naming the item.
#include "server/store_copy.h"

#include <sqlite3.h>

#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "common/policy_codec.h"
#include "common/q_table.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "server/events.h"
#include "server/names.h"
#include "server/store.h"
#include "tests/postgres/pg_test_cluster.h"
#include "tests/service/store_test_util.h"
#include "tests/support/temp_dir.h"

namespace policy_reuse::server {
namespace {

using ::policy_reuse::testing::PgDatabase;
using ::policy_reuse::testing::QueuedJob;
using ::policy_reuse::testing::TempDir;
using ::testing::HasSubstr;

enum class Backend { kSqlite, kPostgres };

// One database of either backend, with raw SQL beside the store.
class TestDb {
 public:
  TestDb(Backend backend, const std::string& dir, const std::string& cluster,
         const std::string& name) {
    if (backend == Backend::kPostgres) {
      pg_ = PgDatabase::Create(cluster);
      uri_ = pg_->uri();
    } else {
      uri_ = dir + "/" + name + ".db";
    }
  }
  const std::string& uri() const { return uri_; }
  void Raw(const std::string& sqlite_sql, const std::string& postgres_sql) const {
    if (pg_ != nullptr) {
      pg_->Exec(postgres_sql);
      return;
    }
    sqlite3* db = nullptr;
    ASSERT_EQ(sqlite3_open(uri_.c_str(), &db), SQLITE_OK);
    sqlite3_busy_timeout(db, 10000);
    char* error = nullptr;
    EXPECT_EQ(sqlite3_exec(db, sqlite_sql.c_str(), nullptr, nullptr, &error), SQLITE_OK)
        << (error ? error : "");
    sqlite3_free(error);
    sqlite3_close(db);
  }

 private:
  std::unique_ptr<PgDatabase> pg_;
  std::string uri_;
};

struct Direction {
  Backend from;
  Backend to;
};

std::string DirectionName(const ::testing::TestParamInfo<Direction>& info) {
  const auto name = [](Backend b) { return b == Backend::kSqlite ? "Sqlite" : "Postgres"; };
  return std::string(name(info.param.from)) + "To" + name(info.param.to);
}

std::string Table(double fill) {
  QTable q(16);
  for (size_t i = 0; i < q.values().size(); ++i) q.mutable_values()[i] = fill + 0.001 * i;
  return EncodeQTableBinary(q);
}

pb::Policy PolicyOf(const std::string& id, const std::string& domain, int x) {
  pb::Policy p;
  p.set_name("policies/" + id);
  p.set_domain("domains/" + domain);
  pb::Cell* goal = p.mutable_task()->add_goals();
  goal->set_x(x);
  goal->set_y(1);
  (*p.mutable_labels())["team"] = "nav";
  (*p.mutable_labels())["v"] = std::to_string(x);
  return p;
}

class StoreCopyTest : public ::testing::TestWithParam<Direction> {
 protected:
  void SetUp() override {
    if (GetParam().from == Backend::kPostgres || GetParam().to == Backend::kPostgres) {
      PR_REQUIRE_POSTGRES(cluster);
      cluster_ = cluster;
    }
    source_db_ = std::make_unique<TestDb>(GetParam().from, dir_.path(), cluster_, "source");
    destination_db_ = std::make_unique<TestDb>(GetParam().to, dir_.path(), cluster_, "destination");
    OpenBoth();
  }
  void TearDown() override {
    from_.reset();
    to_.reset();
  }
  void OpenBoth() {
    from_.reset();
    to_.reset();
    auto from = Store::Open(source_db_->uri());
    ASSERT_TRUE(from.ok()) << from.status();
    from_ = *std::move(from);
    auto to = Store::Open(destination_db_->uri());
    ASSERT_TRUE(to.ok()) << to.status();
    to_ = *std::move(to);
  }
  // Raw SQL on a database needs its store closed (SQLite's flock is
  // advisory, but PostgreSQL and SQLite both see writes only after).
  void RawOnSource(const std::string& sqlite_sql, const std::string& postgres_sql) {
    source_db_->Raw(sqlite_sql, postgres_sql);
  }

  // A job of `from_` that ends in `state` with `trials` progress events,
  // learning policy job-{n} when it succeeds.
  int64_t RunJob(pb::JobState state, int trials, const std::string& request_id = "") {
    Store::NewJob in = QueuedJob(/*skip_library=*/state != pb::JOB_STATE_SUCCEEDED);
    in.job.mutable_spec()->set_domain("domains/maze");
    in.job.mutable_spec()->add_candidate_policies("policies/a");
    in.request_id = request_id;
    in.request_fingerprint = request_id.empty() ? "" : "fingerprint of " + request_id;
    bool existed = false;
    auto job = from_->InsertJob(in, &existed);
    EXPECT_TRUE(job.ok()) << job.status();
    if (!job.ok()) return 0;
    const int64_t id = *ParseJobName("name", job->name());
    auto run = from_->ClaimJob(id, "copy-test");
    EXPECT_TRUE(run.ok()) << run.status();
    if (!run.ok()) return 0;
    pb::Job progress = run->job;
    std::vector<pb::JobEvent> events;
    for (int t = 1; t <= trials; ++t) {
      pb::JobEvent e = StateEvent(pb::JOB_STATE_RUNNING, "trial " + std::to_string(t));
      e.set_sequence(progress.last_sequence() + 1);
      progress.set_last_sequence(e.sequence());
      events.push_back(e);
      if (events.size() == 7) {  // Several rows.
        EXPECT_TRUE(from_->RecordProgress(progress, run->lease, events).ok());
        events.clear();
      }
    }
    pb::Job done = progress;
    done.set_state(state);
    pb::JobEvent end = StateEvent(state, "");
    end.set_sequence(done.last_sequence() + 1);
    done.set_last_sequence(end.sequence());
    events.push_back(end);
    const std::string table = Table(0.5 + id);
    const pb::Policy learned = PolicyOf(DefaultPolicyId(id), "maze", 2);
    const bool keeps = state == pb::JOB_STATE_SUCCEEDED;
    EXPECT_TRUE(from_
                    ->FinishJob(done, run->lease, events, keeps ? &learned : nullptr,
                                keeps ? &table : nullptr)
                    .ok());
    return id;
  }

  // A small library: a domain, three policies, three ended jobs.
  void FillSource() {
    pb::Domain maze;
    maze.set_name("domains/maze");
    maze.set_map_text("#####\n#...#\n#####\n");
    maze.set_width(5);
    maze.set_height(3);
    ASSERT_TRUE(from_->CreateDomain(maze).ok());
    ASSERT_TRUE(from_->InsertPolicy(PolicyOf("a", "maze", 1), Table(0.1)).ok());
    ASSERT_TRUE(from_->InsertPolicy(PolicyOf("b", "office", 3), Table(0.2)).ok());
    ASSERT_TRUE(from_->InsertPolicy(PolicyOf("c", "office", 4), Table(0.3)).ok());
    RunJob(pb::JOB_STATE_SUCCEEDED, 20, "req-1");
    RunJob(pb::JOB_STATE_FAILED, 3);
    RunJob(pb::JOB_STATE_CANCELLED, 9, "req-3");
  }

  // Everything a client can read, with events as stored rows.
  static std::string Dump(Store& store) {
    std::string out;
    std::string after;
    do {
      auto page = store.ListDomains(100, after);
      EXPECT_TRUE(page.ok()) << page.status();
      if (!page.ok()) return out;
      for (const pb::Domain& d : page->items) {
        if (!d.builtin()) out += d.DebugString();
      }
      after = page->next_key;
    } while (!after.empty());
    do {
      auto page = store.ListPolicies({}, 100, after);
      EXPECT_TRUE(page.ok()) << page.status();
      if (!page.ok()) return out;
      for (pb::Policy& p : page->items) {
        const std::string id = IdOfName(p.name());
        auto table = store.GetPolicyTable(id);
        EXPECT_TRUE(table.ok()) << table.status();
        out += p.name() + " checksum " + std::to_string(p.checksum()) + " table crc " +
               std::to_string(QTableChecksum(table.value_or(""))) + "\n";
        out += p.DebugString();
      }
      after = page->next_key;
    } while (!after.empty());
    do {
      auto page = store.ListJobs(pb::JOB_STATE_UNSPECIFIED, 100, after);
      EXPECT_TRUE(page.ok()) << page.status();
      if (!page.ok()) return out;
      for (const pb::Job& j : page->items) {
        out += j.DebugString();
        const int64_t id = *ParseJobName("name", j.name());
        auto rows = store.ReadEventBatches(id, 0, 1000);
        EXPECT_TRUE(rows.ok()) << rows.status();
        for (const EventBatch& b : rows.value_or(std::vector<EventBatch>{})) {
          out += "row " + std::to_string(b.first_sequence()) + ".." +
                 std::to_string(b.last_sequence()) + " " + std::to_string(b.Encode().size()) +
                 " bytes\n";
          b.ForEachAfter(j.name(), 0, [&](const pb::JobEvent& e) { out += e.DebugString(); });
        }
      }
      after = page->next_key;
    } while (!after.empty());
    return out;
  }

  TempDir dir_;
  std::string cluster_;
  std::unique_ptr<TestDb> source_db_;
  std::unique_ptr<TestDb> destination_db_;
  std::unique_ptr<Store> from_;
  std::unique_ptr<Store> to_;
};

INSTANTIATE_TEST_SUITE_P(Directions, StoreCopyTest,
                         ::testing::Values(Direction{Backend::kSqlite, Backend::kPostgres},
                                           Direction{Backend::kPostgres, Backend::kSqlite},
                                           Direction{Backend::kSqlite, Backend::kSqlite},
                                           Direction{Backend::kPostgres, Backend::kPostgres}),
                         DirectionName);

TEST_P(StoreCopyTest, EverythingReadsBackTheSameFromTheDestination) {
  ASSERT_NO_FATAL_FAILURE(FillSource());
  const std::string before = Dump(*from_);
  ASSERT_THAT(before, HasSubstr("policies/job-1"));
  auto report = CopyStore(*from_, *to_);
  ASSERT_TRUE(report.ok()) << report.status();
  EXPECT_EQ(report->domains.copied, 1);
  EXPECT_EQ(report->policies.copied, 4);  // a, b, c and the learned job-1.
  EXPECT_EQ(report->jobs.copied, 3);
  EXPECT_GE(report->event_rows, 9);
  EXPECT_TRUE(report->left_behind.empty());
  EXPECT_EQ(Dump(*to_), before);
  EXPECT_EQ(Dump(*from_), before);  // The source is as it was.
  // The request ids came along, and the destination's ids go on.
  auto retried = to_->FindJobByRequestId("req-3", "fingerprint of req-3");
  ASSERT_TRUE(retried.ok()) << retried.status();
  EXPECT_EQ(retried->name(), "jobs/3");
  Store::NewJob next = QueuedJob();
  next.job.mutable_spec()->set_domain("domains/maze");
  bool existed = false;
  auto job = to_->InsertJob(next, &existed);
  ASSERT_TRUE(job.ok()) << job.status();
  EXPECT_EQ(job->name(), "jobs/4");
}

TEST_P(StoreCopyTest, ADestinationWithDataIsRefusedUnlessMergingIdenticalItems) {
  ASSERT_NO_FATAL_FAILURE(FillSource());
  ASSERT_TRUE(CopyStore(*from_, *to_).ok());
  const std::string copied = Dump(*to_);

  const auto again = CopyStore(*from_, *to_);
  ASSERT_FALSE(again.ok());
  EXPECT_TRUE(absl::IsFailedPrecondition(again.status())) << again.status();
  EXPECT_THAT(std::string(again.status().message()), HasSubstr("the destination is not empty"));
  EXPECT_THAT(std::string(again.status().message()), HasSubstr("domains/maze"));
  EXPECT_THAT(std::string(again.status().message()), HasSubstr("--merge"));

  // Merging the same library again finds everything identical.
  auto merged = CopyStore(*from_, *to_, {.merge = true});
  ASSERT_TRUE(merged.ok()) << merged.status();
  EXPECT_EQ(merged->domains.copied + merged->policies.copied + merged->jobs.copied, 0);
  EXPECT_EQ(merged->domains.identical, 1);
  EXPECT_EQ(merged->policies.identical, 4);
  EXPECT_EQ(merged->jobs.identical, 3);

  // New items are added; one that differs stops the merge before it writes.
  ASSERT_TRUE(from_->InsertPolicy(PolicyOf("d", "office", 5), Table(0.4)).ok());
  ASSERT_TRUE(from_->DeletePolicy("b").ok());
  ASSERT_TRUE(from_->InsertPolicy(PolicyOf("b", "office", 3), Table(0.9)).ok());
  const auto conflict = CopyStore(*from_, *to_, {.merge = true});
  ASSERT_FALSE(conflict.ok());
  EXPECT_TRUE(absl::IsFailedPrecondition(conflict.status())) << conflict.status();
  EXPECT_THAT(std::string(conflict.status().message()), HasSubstr("nothing was copied"));
  EXPECT_THAT(std::string(conflict.status().message()),
              HasSubstr("policies/b is in the destination already, with checksum"));
  EXPECT_EQ(Dump(*to_), copied);
  EXPECT_TRUE(absl::IsNotFound(to_->GetPolicy("d").status()));

  ASSERT_TRUE(from_->DeletePolicy("b").ok());
  ASSERT_TRUE(from_->InsertPolicy(PolicyOf("b", "office", 3), Table(0.2)).ok());
  auto added = CopyStore(*from_, *to_, {.merge = true});
  ASSERT_TRUE(added.ok()) << added.status();
  EXPECT_EQ(added->policies.copied, 1);
  EXPECT_EQ(*to_->GetPolicyTable("d"), Table(0.4));
}

TEST_P(StoreCopyTest, DamagedSourceRowsAreNamedAndNothingIsWritten) {
  ASSERT_NO_FATAL_FAILURE(FillSource());
  from_.reset();
  RawOnSource("UPDATE policies SET checksum = checksum + 1 WHERE id = 'b'",
              "UPDATE policies SET checksum = checksum + 1 WHERE id = 'b'");
  RawOnSource("UPDATE jobs SET data = x'ff01' WHERE id = 2",
              "UPDATE jobs SET data = '\\xff01'::bytea WHERE id = 2");
  ASSERT_NO_FATAL_FAILURE(OpenBoth());
  const auto refused = CopyStore(*from_, *to_);
  ASSERT_FALSE(refused.ok());
  EXPECT_TRUE(absl::IsDataLoss(refused.status())) << refused.status();
  const std::string message(refused.status().message());
  EXPECT_THAT(message, HasSubstr("nothing was copied: 2 problems"));
  EXPECT_THAT(message, HasSubstr("stored Q table of policies/b fails its checksum"));
  EXPECT_THAT(message, HasSubstr("jobs/2: the stored job does not parse"));
  EXPECT_EQ(Dump(*to_), "");

  auto skipped = CopyStore(*from_, *to_, {.skip_damaged = true});
  ASSERT_TRUE(skipped.ok()) << skipped.status();
  EXPECT_EQ(skipped->policies.copied, 3);
  EXPECT_EQ(skipped->jobs.copied, 2);
  EXPECT_THAT(skipped->left_behind,
              ::testing::ElementsAre(HasSubstr("policies/b"), HasSubstr("jobs/2")));
  EXPECT_TRUE(absl::IsNotFound(to_->GetPolicy("b").status()));
  EXPECT_TRUE(absl::IsNotFound(to_->GetJob(2).status()));
  EXPECT_TRUE(to_->GetJob(3).ok());
}

TEST_P(StoreCopyTest, QueuedAndRunningJobsAreRefusedOrLeftBehind) {
  ASSERT_NO_FATAL_FAILURE(FillSource());
  const Store::NewJob in = QueuedJob();
  bool existed = false;
  ASSERT_TRUE(from_->InsertJob(in, &existed).ok());
  ASSERT_TRUE(from_->InsertJob(in, &existed).ok());
  ASSERT_TRUE(from_->ClaimJob(5, "copy-test").ok());
  const auto refused = CopyStore(*from_, *to_);
  ASSERT_FALSE(refused.ok());
  EXPECT_TRUE(absl::IsFailedPrecondition(refused.status())) << refused.status();
  EXPECT_THAT(std::string(refused.status().message()), HasSubstr("jobs/4 is JOB_STATE_QUEUED"));
  EXPECT_THAT(std::string(refused.status().message()), HasSubstr("jobs/5 is JOB_STATE_RUNNING"));
  EXPECT_THAT(std::string(refused.status().message()), HasSubstr("--skip_active_jobs"));
  EXPECT_EQ(Dump(*to_), "");

  auto skipped = CopyStore(*from_, *to_, {.skip_active_jobs = true});
  ASSERT_TRUE(skipped.ok()) << skipped.status();
  EXPECT_EQ(skipped->jobs.copied, 3);
  EXPECT_EQ(skipped->left_behind.size(), 2u);
  EXPECT_TRUE(absl::IsNotFound(to_->GetJob(4).status()));
}

}  // namespace
}  // namespace policy_reuse::server
