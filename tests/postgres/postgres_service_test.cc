// prserver on PostgreSQL (--db=postgresql://...), as a client sees it: a
// real prserver process on a fresh database of the test cluster, driven
// through the generated client. Submit, watch, finish, restart (graceful
// and SIGKILL), cancel; the learned policy is the one prserver on SQLite
// learns for the same spec, bit for bit; a server that cannot use its
// database says why and exits.
#include <chrono>
#include <set>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/time/time.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/postgres/pg_test_cluster.h"
#include "tests/postgres/private_cluster.h"
#include "tests/service/server_process.h"
#include "tests/service/test_util.h"
#include "tests/support/prserver_process.h"

namespace policy_reuse::testing {
namespace {

using ::testing::HasSubstr;

// Runs prserver with `flags` until it exits (at most 30 s), with what it
// printed on stderr.
PrserverExit RunPrserver(const TempDir& dir, const std::vector<std::string>& flags) {
  std::vector<std::string> args = {"--listen=127.0.0.1:0"};
  args.insert(args.end(), flags.begin(), flags.end());
  return RunPrserverToExit(args, dir.path() + "/refused.stderr", absl::Seconds(30));
}

void ExpectEachTrialOnce(const std::vector<pb::JobEvent>& events, int trials) {
  std::set<int> seen;
  for (const auto& e : events) {
    if (e.has_trial()) {
      EXPECT_TRUE(seen.insert(e.trial().trial()).second) << e.trial().trial();
    }
  }
  EXPECT_EQ(static_cast<int>(seen.size()), trials);
}

// Slow by construction, not by the machine's speed: with gamma 0 the
// learned values carry no path to the goal, so most trials run all H = 1000
// steps (seconds of work in all), while the tests act after a few hundred
// events (milliseconds).

// A prserver (one worker) on a fresh database of the cluster at `cluster`.
class PostgresServerTest : public ::testing::Test {
 protected:
  void Serve(const std::string& cluster, const std::vector<std::string>& flags = {}) {
    pg_ = PgDatabase::Create(cluster);
    std::vector<std::string> all = {"--db=" + pg_->uri(), "--workers=1"};
    all.insert(all.end(), flags.begin(), flags.end());
    server_ = std::make_unique<ServerProcess>(dir_.path() + "/server", all);
    server_->Start();
    stub_ = server_->NewStub();
  }
  void TearDown() override {
    stub_.reset();
    server_.reset();
    pg_.reset();
  }

  TempDir dir_;
  std::unique_ptr<PgDatabase> pg_;
  std::unique_ptr<ServerProcess> server_;
  std::unique_ptr<pb::PolicyReuse::Stub> stub_;
};

class PostgresServiceTest : public PostgresServerTest {
 protected:
  void SetUp() override {
    PR_REQUIRE_POSTGRES(cluster);
    // A crashed server's jobs wait for its leases to expire: short ones.
    Serve(cluster, {"--lease_seconds=1"});
  }
  void Restart() {
    ASSERT_EQ(server_->Stop(), 0);
    server_->Start();
    stub_ = server_->NewStub();
  }
};

TEST_F(PostgresServiceTest, AJobLearnsBitForBitWhatItLearnsOnSqlite) {
  ImportOfficeLibrary(*stub_);
  const pb::JobSpec spec = OfficeSpec(12, 15, 21);
  const pb::Job job = Submit(*stub_, spec);
  EXPECT_EQ(job.name(), "jobs/1");
  const WatchResult watched = Watch(*stub_, job.name());
  ASSERT_TRUE(watched.status.ok()) << watched.status.error_message();
  ExpectGapless(watched.events);
  EXPECT_EQ(CountTrialEvents(watched.events), 2000);
  EXPECT_EQ(watched.events.back().state_change().state(), pb::JOB_STATE_SUCCEEDED);
  const pb::Job done = WaitForState(*stub_, job.name(), pb::JOB_STATE_SUCCEEDED);
  const std::string learned = "policies/" + done.spec().policy_id();
  EXPECT_EQ(learned, "policies/job-1");
  const std::vector<double> on_postgres = PolicyValues(*stub_, learned);
  ASSERT_FALSE(on_postgres.empty());
  // A replay after the end is the same stream.
  const WatchResult replay = Watch(*stub_, job.name());
  ASSERT_EQ(replay.events.size(), watched.events.size());
  for (size_t i = 0; i < replay.events.size(); ++i) {
    ASSERT_EQ(replay.events[i].SerializeAsString(), watched.events[i].SerializeAsString()) << i;
  }

  ServerProcess sqlite(dir_.path() + "/library.db", {"--workers=1"});
  sqlite.Start();
  auto sqlite_stub = sqlite.NewStub();
  ImportOfficeLibrary(*sqlite_stub);
  const pb::Job twin = Submit(*sqlite_stub, spec);
  WaitForState(*sqlite_stub, twin.name(), pb::JOB_STATE_SUCCEEDED);
  EXPECT_EQ(PolicyValues(*sqlite_stub, "policies/job-1"), on_postgres);
}

TEST_F(PostgresServiceTest, RunningAndQueuedJobsFinishAfterAGracefulRestart) {
  ImportOfficeLibrary(*stub_);
  pb::JobSpec long_spec = SlowReuseSpec(15000, 11);
  long_spec.set_policy_id("long");
  const pb::Job running = Submit(*stub_, long_spec);
  pb::JobSpec short_spec = OfficeSpec(10, 17, 12);
  short_spec.set_policy_id("short");
  const pb::Job queued = Submit(*stub_, short_spec);

  const WatchResult before = Watch(*stub_, running.name(), 0, 400);
  ASSERT_EQ(before.events.size(), 400u);
  Restart();

  const pb::Job resumed = WaitForState(*stub_, running.name(), pb::JOB_STATE_SUCCEEDED);
  ASSERT_EQ(resumed.restarts(), 1) << "the job ended before the restart; the test tested nothing";
  EXPECT_EQ(WaitForState(*stub_, queued.name(), pb::JOB_STATE_SUCCEEDED).restarts(), 0);
  const WatchResult all = Watch(*stub_, running.name());
  ASSERT_TRUE(all.status.ok());
  ExpectGapless(all.events);
  ExpectEachTrialOnce(all.events, 15000);
  for (size_t i = 0; i < before.events.size(); ++i) {
    ASSERT_EQ(all.events[i].SerializeAsString(), before.events[i].SerializeAsString()) << i;
  }
  // The resumed job learned exactly what an uninterrupted run learns.
  long_spec.set_policy_id("long-again");
  const pb::Job again = Submit(*stub_, long_spec);
  WaitForState(*stub_, again.name(), pb::JOB_STATE_SUCCEEDED);
  EXPECT_EQ(PolicyValues(*stub_, "policies/long"), PolicyValues(*stub_, "policies/long-again"));
}

TEST_F(PostgresServiceTest, ARunningJobSurvivesACrashOfTheServer) {
  ImportOfficeLibrary(*stub_);
  const pb::Job job = Submit(*stub_, SlowReuseSpec(20000, 13));
  const WatchResult before = Watch(*stub_, job.name(), 0, 1000);
  ASSERT_EQ(before.events.size(), 1000u);
  server_->Kill();
  server_->Start();
  stub_ = server_->NewStub();
  const WatchResult rest = Watch(*stub_, job.name(), before.events.back().sequence());
  ASSERT_TRUE(rest.status.ok()) << rest.status.error_message();
  ExpectGapless(rest.events, before.events.back().sequence());
  std::vector<pb::JobEvent> all = before.events;
  all.insert(all.end(), rest.events.begin(), rest.events.end());
  ExpectEachTrialOnce(all, 20000);
  EXPECT_EQ(all.back().state_change().state(), pb::JOB_STATE_SUCCEEDED);
  EXPECT_EQ(WaitForState(*stub_, job.name(), pb::JOB_STATE_SUCCEEDED).restarts(), 1);
}

TEST_F(PostgresServiceTest, ACancelledRunningJobEndsCancelledWithoutAPolicy) {
  ImportOfficeLibrary(*stub_);
  pb::JobSpec spec = SlowReuseSpec(1000000, 14);
  spec.set_policy_id("never");
  const pb::Job job = Submit(*stub_, spec);
  ASSERT_EQ(Watch(*stub_, job.name(), 0, 50).events.size(), 50u);
  grpc::ClientContext context;
  pb::CancelJobRequest cancel;
  cancel.set_name(job.name());
  pb::Job cancelled;
  ASSERT_TRUE(stub_->CancelJob(&context, cancel, &cancelled).ok());
  const pb::Job ended = WaitForState(*stub_, job.name(), pb::JOB_STATE_CANCELLED);
  const WatchResult all = Watch(*stub_, job.name());
  ExpectGapless(all.events);
  EXPECT_EQ(all.events.back().state_change().state(), pb::JOB_STATE_CANCELLED);
  EXPECT_EQ(all.events.back().sequence(), ended.last_sequence());
  grpc::ClientContext get_context;
  pb::GetPolicyRequest get;
  get.set_name("policies/never");
  pb::Policy policy;
  EXPECT_EQ(stub_->GetPolicy(&get_context, get, &policy).error_code(), grpc::StatusCode::NOT_FOUND);
}

TEST_F(PostgresServiceTest, AServerThatCannotUseItsDatabaseSaysWhyAndExits) {
  const PrserverExit unreachable =
      RunPrserver(dir_, {"--db=postgresql://prtest@127.0.0.1:1/nowhere"});
  EXPECT_EQ(unreachable.exit_code(), 1) << unreachable.stderr_text;
  EXPECT_THAT(unreachable.stderr_text, HasSubstr("prserver: cannot connect to PostgreSQL at "
                                                 "postgresql://prtest@127.0.0.1:1/nowhere: "));

  auto newer = PgDatabase::Create(pg_->uri().substr(0, pg_->uri().rfind('/')));
  newer->Exec("CREATE TABLE schema_version(version INTEGER NOT NULL)");
  newer->Exec("INSERT INTO schema_version VALUES(99)");
  const PrserverExit wrong = RunPrserver(dir_, {"--db=" + newer->uri()});
  EXPECT_EQ(wrong.exit_code(), 1) << wrong.stderr_text;
  EXPECT_THAT(wrong.stderr_text, HasSubstr("has schema version 99; this prserver knows up to 2. "
                                           "Upgrade prserver."));

  const PrserverExit password =
      RunPrserver(dir_, {"--db=postgresql://prtest:hunter2@127.0.0.1:1/nowhere"});
  EXPECT_EQ(password.exit_code(), 1) << password.stderr_text;
  EXPECT_THAT(password.stderr_text, HasSubstr("PGPASSFILE"));
  EXPECT_THAT(password.stderr_text, ::testing::Not(HasSubstr("hunter2")));
}

// A cluster of its own, as it restarts the database under a running
// prserver (the shared one serves other tests at the same time).
class PostgresRestartTest : public PostgresServerTest {
 protected:
  void SetUp() override {
    PR_REQUIRE_POSTGRES(shared);
    cluster_ = std::make_unique<PrivateCluster>(dir_.path() + "/cluster");
    const absl::Status started = cluster_->Start();
    ASSERT_TRUE(started.ok()) << started;
    Serve(cluster_->uri());
  }
  void TearDown() override {
    PostgresServerTest::TearDown();
    cluster_.reset();  // After the server and its database.
  }

  std::unique_ptr<PrivateCluster> cluster_;
};

TEST_F(PostgresRestartTest, ARunningJobGoesOnAcrossARestartOfTheDatabase) {
  ImportOfficeLibrary(*stub_);
  pb::JobSpec spec = SlowReuseSpec(60000, 15);
  spec.set_policy_id("through");
  const pb::Job job = Submit(*stub_, spec);
  const WatchResult before = Watch(*stub_, job.name(), 0, 300);
  ASSERT_EQ(before.events.size(), 300u);
  ASSERT_EQ(cluster_->Run("restart"), 0);
  // Read back through a store whose sessions all ended: still running, so
  // the restart came in the middle of the run.
  const pb::Job during = GetJob(*stub_, job.name());
  ASSERT_EQ(during.state(), pb::JOB_STATE_RUNNING) << "the job ended before the restart";
  const pb::Job done = WaitForState(*stub_, job.name(), pb::JOB_STATE_SUCCEEDED);
  EXPECT_EQ(done.restarts(), 0) << "the job was to go on, not to start over";
  const WatchResult all = Watch(*stub_, job.name());
  ASSERT_TRUE(all.status.ok()) << all.status.error_message();
  ExpectGapless(all.events);
  ExpectEachTrialOnce(all.events, 60000);
  // Nothing was lost or changed by the restart: the same policy as a run
  // that saw none.
  spec.set_policy_id("calm");
  const pb::Job again = Submit(*stub_, spec);
  WaitForState(*stub_, again.name(), pb::JOB_STATE_SUCCEEDED);
  EXPECT_EQ(PolicyValues(*stub_, "policies/through"), PolicyValues(*stub_, "policies/calm"));
}

}  // namespace
}  // namespace policy_reuse::testing
