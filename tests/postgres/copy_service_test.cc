// `prserver copy` end to end: a library built by a real prserver on a
// SQLite file is copied to a fresh PostgreSQL database of the test cluster
// and back to a new SQLite file, each by the prserver binary, and a prserver
// on each copy serves what the first one served: the same domains, the same
// policies (byte-identical exports, the same checksums), the same jobs and
// the same event streams, and goes on numbering jobs after them. A corrupt
// policy in the source is reported and nothing is copied; the command's
// mistakes are refused saying why.
#include <sqlite3.h>

#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "absl/time/time.h"
#include "gmock/gmock.h"
#include "google/protobuf/util/message_differencer.h"
#include "gtest/gtest.h"
#include "tests/postgres/pg_test_cluster.h"
#include "tests/service/server_process.h"
#include "tests/service/test_util.h"
#include "tests/support/prserver_process.h"

namespace policy_reuse::testing {
namespace {

using ::google::protobuf::util::MessageDifferencer;
using ::testing::HasSubstr;

PrserverExit Copy(const TempDir& dir, const std::string& from, const std::string& to,
                  std::vector<std::string> more = {}) {
  std::vector<std::string> args = {"copy", "--from=" + from, "--to=" + to};
  args.insert(args.end(), more.begin(), more.end());
  return RunPrserverToExit(args, dir.path() + "/copy.stderr", absl::Seconds(60));
}

// What a client reads from a server: every domain, policy (with its
// exported bytes), job and job's event stream.
struct Library {
  std::vector<pb::Domain> domains;
  std::vector<pb::Policy> policies;
  std::map<std::string, std::string> exports;
  std::vector<pb::Job> jobs;
  std::map<std::string, std::vector<pb::JobEvent>> events;
};

Library Read(pb::PolicyReuse::Stub& stub) {
  Library library;
  {
    grpc::ClientContext context;
    pb::ListDomainsRequest request;
    request.set_page_size(1000);
    pb::ListDomainsResponse response;
    EXPECT_TRUE(stub.ListDomains(&context, request, &response).ok());
    library.domains.assign(response.domains().begin(), response.domains().end());
  }
  {
    grpc::ClientContext context;
    pb::ListPoliciesRequest request;
    request.set_page_size(1000);
    pb::ListPoliciesResponse response;
    EXPECT_TRUE(stub.ListPolicies(&context, request, &response).ok());
    library.policies.assign(response.policies().begin(), response.policies().end());
  }
  for (const pb::Policy& p : library.policies)
    library.exports[p.name()] = ExportBinary(stub, p.name());
  {
    grpc::ClientContext context;
    pb::ListJobsRequest request;
    request.set_page_size(1000);
    pb::ListJobsResponse response;
    EXPECT_TRUE(stub.ListJobs(&context, request, &response).ok());
    library.jobs.assign(response.jobs().begin(), response.jobs().end());
  }
  for (const pb::Job& j : library.jobs) {
    const WatchResult watched = Watch(stub, j.name());
    EXPECT_TRUE(watched.status.ok()) << j.name() << ": " << watched.status.error_message();
    library.events[j.name()] = watched.events;
  }
  return library;
}

template <typename Message>
void ExpectSameMessages(const std::vector<Message>& a, const std::vector<Message>& b) {
  ASSERT_EQ(a.size(), b.size());
  for (size_t i = 0; i < a.size(); ++i) {
    EXPECT_TRUE(MessageDifferencer::Equals(a[i], b[i])) << a[i].DebugString() << "\nagainst\n"
                                                        << b[i].DebugString();
  }
}

// The built-in office domain is each database's own (its create_time
// differs); every other item must be the same.
void ExpectSameLibrary(const Library& a, const Library& b) {
  const auto without_builtin = [](const std::vector<pb::Domain>& all) {
    std::vector<pb::Domain> out;
    for (const pb::Domain& d : all) {
      if (!d.builtin()) out.push_back(d);
    }
    return out;
  };
  ExpectSameMessages(without_builtin(a.domains), without_builtin(b.domains));
  ExpectSameMessages(a.policies, b.policies);
  EXPECT_EQ(a.exports, b.exports);
  ExpectSameMessages(a.jobs, b.jobs);
  ASSERT_EQ(a.events.size(), b.events.size());
  for (const auto& [job, events] : a.events) {
    ASSERT_EQ(b.events.count(job), 1u) << job;
    const std::vector<pb::JobEvent>& other = b.events.at(job);
    ASSERT_EQ(events.size(), other.size()) << job;
    for (size_t i = 0; i < events.size(); ++i) {
      ASSERT_EQ(events[i].SerializeAsString(), other[i].SerializeAsString()) << job << " " << i;
    }
  }
}

class CopyServiceTest : public ::testing::Test {
 protected:
  void SetUp() override {
    PR_REQUIRE_POSTGRES(cluster);
    pg_ = PgDatabase::Create(cluster);
  }

  TempDir dir_;
  std::unique_ptr<PgDatabase> pg_;
};

TEST_F(CopyServiceTest, ALibraryMovesFromSqliteToPostgresAndBackServingTheSame) {
  const std::string sqlite_db = dir_.path() + "/library.db";
  ServerProcess sqlite(sqlite_db, {"--workers=1"});
  ASSERT_NO_FATAL_FAILURE(sqlite.Start());
  auto stub = sqlite.NewStub();
  ImportOfficeLibrary(*stub);
  {
    pb::CreateDomainRequest request;
    request.set_domain_id("maze");
    request.mutable_domain()->set_map_text("#######\n#.....#\n#.#.#.#\n#.....#\n#######\n");
    grpc::ClientContext context;
    pb::Domain created;
    ASSERT_TRUE(stub->CreateDomain(&context, request, &created).ok());
  }
  const pb::Job reused = Submit(*stub, OfficeSpec(12, 15, 21));
  pb::Job idempotent;
  {
    pb::SubmitTaskRequest request;
    *request.mutable_spec() = OfficeSpec(10, 17, 22);
    request.mutable_spec()->set_policy_id("kept");
    request.set_request_id("move-me");
    grpc::ClientContext context;
    ASSERT_TRUE(stub->SubmitTask(&context, request, &idempotent).ok());
  }
  const pb::Job slow = Submit(*stub, SlowOfficeSpec());
  {
    pb::CancelJobRequest request;
    request.set_name(slow.name());
    grpc::ClientContext context;
    pb::Job cancelled;
    ASSERT_TRUE(stub->CancelJob(&context, request, &cancelled).ok());
  }
  WaitForState(*stub, reused.name(), pb::JOB_STATE_SUCCEEDED);
  WaitForState(*stub, idempotent.name(), pb::JOB_STATE_SUCCEEDED);
  WaitForState(*stub, slow.name(), pb::JOB_STATE_CANCELLED);
  const Library original = Read(*stub);
  ASSERT_EQ(original.policies.size(), 6u);  // omega1..4, job-1, kept.
  ASSERT_EQ(original.jobs.size(), 3u);

  // Not while a server has the source open.
  const PrserverExit busy = Copy(dir_, sqlite_db, pg_->uri());
  EXPECT_EQ(busy.exit_code(), 1) << busy.stderr_text;
  EXPECT_THAT(busy.stderr_text, HasSubstr("is in use by another prserver"));
  EXPECT_THAT(busy.stderr_text, HasSubstr("stop that prserver first"));
  stub.reset();
  ASSERT_EQ(sqlite.Stop(), 0);

  const PrserverExit to_postgres = Copy(dir_, sqlite_db, pg_->uri());
  ASSERT_EQ(to_postgres.exit_code(), 0) << to_postgres.stderr_text;
  ServerProcess postgres(dir_.path() + "/pg-server", {"--db=" + pg_->uri(), "--workers=1"});
  ASSERT_NO_FATAL_FAILURE(postgres.Start());
  auto pg_stub = postgres.NewStub();
  const Library on_postgres = Read(*pg_stub);
  ExpectSameLibrary(original, on_postgres);
  for (const pb::Policy& p : on_postgres.policies) {
    // The checksum is the CRC-32 of the export without its 4-byte trailer,
    // whose value it is: recomputed here from the bytes served.
    const std::string& bytes = on_postgres.exports.at(p.name());
    ASSERT_GT(bytes.size(), 4u);
    uint32_t trailer = 0;
    for (int i = 0; i < 4; ++i) {
      trailer |= static_cast<uint32_t>(static_cast<unsigned char>(bytes[bytes.size() - 4 + i]))
                 << (8 * i);
    }
    EXPECT_EQ(p.checksum(), trailer) << p.name();
  }
  // A retry of a copied submission is the copied job; a new one comes next.
  {
    pb::SubmitTaskRequest request;
    *request.mutable_spec() = OfficeSpec(10, 17, 22);
    request.mutable_spec()->set_policy_id("kept");
    request.set_request_id("move-me");
    grpc::ClientContext context;
    pb::Job again;
    ASSERT_TRUE(pg_stub->SubmitTask(&context, request, &again).ok());
    EXPECT_EQ(again.name(), idempotent.name());
  }
  pb::JobSpec next_spec = OfficeSpec(3, 3, 23);
  next_spec.add_candidate_policies("policies/kept");
  const pb::Job next = Submit(*pg_stub, next_spec);
  EXPECT_EQ(next.name(), "jobs/4");
  WaitForState(*pg_stub, next.name(), pb::JOB_STATE_SUCCEEDED);
  const Library grown = Read(*pg_stub);
  pg_stub.reset();
  ASSERT_EQ(postgres.Stop(), 0);

  const std::string back_db = dir_.path() + "/back/library.db";
  const PrserverExit to_sqlite = Copy(dir_, pg_->uri(), back_db);
  ASSERT_EQ(to_sqlite.exit_code(), 0) << to_sqlite.stderr_text;
  ServerProcess back(back_db, {"--workers=1"});
  ASSERT_NO_FATAL_FAILURE(back.Start());
  auto back_stub = back.NewStub();
  ExpectSameLibrary(grown, Read(*back_stub));
}

TEST_F(CopyServiceTest, ACorruptPolicyInTheSourceIsReportedAndNothingIsCopied) {
  const std::string sqlite_db = dir_.path() + "/library.db";
  {
    ServerProcess sqlite(sqlite_db, {"--workers=1"});
    ASSERT_NO_FATAL_FAILURE(sqlite.Start());
    ImportOfficeLibrary(*sqlite.NewStub());
    ASSERT_EQ(sqlite.Stop(), 0);
  }
  // Bytes that rotted on disk: the same length, other values.
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open(sqlite_db.c_str(), &db), SQLITE_OK);
  ASSERT_EQ(sqlite3_exec(db,
                         "UPDATE policies SET q_table = zeroblob(length(q_table)) "
                         "WHERE id = 'omega2'",
                         nullptr, nullptr, nullptr),
            SQLITE_OK);
  sqlite3_close(db);

  const PrserverExit refused = Copy(dir_, sqlite_db, pg_->uri());
  EXPECT_EQ(refused.exit_code(), 1) << refused.stderr_text;
  EXPECT_THAT(refused.stderr_text, HasSubstr("nothing was copied: 1 problem"));
  EXPECT_THAT(refused.stderr_text,
              HasSubstr("stored Q table of policies/omega2 fails its checksum"));
  EXPECT_THAT(refused.stderr_text, HasSubstr("--skip_damaged"));
  EXPECT_EQ(pg_->Query("SELECT COUNT(*) FROM policies"), "0");

  // Told to, it copies the rest and says what it left behind.
  const PrserverExit skipped = Copy(dir_, sqlite_db, pg_->uri(), {"--skip_damaged"});
  EXPECT_EQ(skipped.exit_code(), 0) << skipped.stderr_text;
  EXPECT_EQ(pg_->Query("SELECT COUNT(*) FROM policies"), "3");
  EXPECT_EQ(pg_->Query("SELECT COUNT(*) FROM policies WHERE id = 'omega2'"), "0");
}

TEST_F(CopyServiceTest, MistakesAreRefusedSayingWhy) {
  const PrserverExit missing = Copy(dir_, dir_.path() + "/typo.db", pg_->uri());
  EXPECT_EQ(missing.exit_code(), 1) << missing.stderr_text;
  EXPECT_THAT(missing.stderr_text, HasSubstr("--from: there is no SQLite database at"));

  const PrserverExit same = Copy(dir_, pg_->uri(), pg_->uri());
  EXPECT_EQ(same.exit_code(), 2) << same.stderr_text;
  EXPECT_THAT(same.stderr_text, HasSubstr("--from and --to are the same database"));

  const std::string with_password = "postgresql://prtest:hunter2@" +
                                    pg_->uri().substr(std::string("postgresql://prtest@").size());
  const PrserverExit password = Copy(dir_, dir_.path() + "/a.db", with_password);
  EXPECT_EQ(password.exit_code(), 2) << password.stderr_text;
  EXPECT_THAT(password.stderr_text, HasSubstr("PGPASSFILE"));
  EXPECT_THAT(password.stderr_text, ::testing::Not(HasSubstr("hunter2")));

  const PrserverExit unknown = RunPrserverToExit({"copy", "--form=x"}, dir_.path() + "/u.stderr");
  EXPECT_EQ(unknown.exit_code(), 2) << unknown.stderr_text;
  EXPECT_THAT(unknown.stderr_text, HasSubstr("unknown argument '--form=x'"));

  // A destination with data: refused without --merge, which then finds
  // everything there already.
  const std::string sqlite_db = dir_.path() + "/library.db";
  {
    ServerProcess sqlite(sqlite_db, {"--workers=1"});
    ASSERT_NO_FATAL_FAILURE(sqlite.Start());
    ImportOfficeLibrary(*sqlite.NewStub());
    ASSERT_EQ(sqlite.Stop(), 0);
  }
  ASSERT_EQ(Copy(dir_, sqlite_db, pg_->uri()).exit_code(), 0);
  const PrserverExit twice = Copy(dir_, sqlite_db, pg_->uri());
  EXPECT_EQ(twice.exit_code(), 1) << twice.stderr_text;
  EXPECT_THAT(twice.stderr_text,
              HasSubstr("the destination is not empty (it holds policies/omega1"));
  EXPECT_EQ(Copy(dir_, sqlite_db, pg_->uri(), {"--merge"}).exit_code(), 0);
  EXPECT_EQ(pg_->Query("SELECT COUNT(*) FROM policies"), "4");
}

// Replicas share their database by design, so only their sessions show
// them: a copy from or to a PostgreSQL database a prserver runs on is
// refused, naming it, unless --force; once it stopped, the copy goes on.
TEST_F(CopyServiceTest, ACopyIsRefusedWhilePrserverReplicasRunOnThePostgresDatabase) {
  PrserverProcess replica({.db_path = dir_.path() + "/replica", .flags = {"--db=" + pg_->uri()}});
  ASSERT_TRUE(replica.Start().ok());
  ImportOfficeLibrary(*replica.NewStub());
  const std::string out = dir_.path() + "/out.db";
  const PrserverExit from_busy = Copy(dir_, pg_->uri(), out);
  EXPECT_EQ(from_busy.exit_code(), 1) << from_busy.stderr_text;
  EXPECT_THAT(from_busy.stderr_text,
              HasSubstr("--from: " + pg_->uri() + " is in use by 1 prserver (prserver "));
  EXPECT_THAT(from_busy.stderr_text, HasSubstr(":" + std::to_string(replica.pid()) + ")"));
  EXPECT_THAT(from_busy.stderr_text, HasSubstr("--force"));
  EXPECT_FALSE(std::filesystem::exists(out)) << "nothing is written when refused";

  const PrserverExit forced = Copy(dir_, pg_->uri(), out, {"--force"});
  ASSERT_EQ(forced.exit_code(), 0) << forced.stderr_text;
  // As the destination too.
  auto other = PgDatabase::Create(pg_->uri().substr(0, pg_->uri().rfind('/')));
  PrserverProcess second({.db_path = dir_.path() + "/second", .flags = {"--db=" + other->uri()}});
  ASSERT_TRUE(second.Start().ok());
  const PrserverExit to_busy = Copy(dir_, out, other->uri());
  EXPECT_EQ(to_busy.exit_code(), 1) << to_busy.stderr_text;
  EXPECT_THAT(to_busy.stderr_text, HasSubstr("--to: " + other->uri() + " is in use by 1 prserver"));
  EXPECT_EQ(other->Query("SELECT COUNT(*) FROM policies"), "0");

  ASSERT_EQ(second.Stop(), 0);
  const PrserverExit after = Copy(dir_, out, other->uri());
  EXPECT_EQ(after.exit_code(), 0) << after.stderr_text;
  EXPECT_EQ(other->Query("SELECT COUNT(*) FROM policies"), "4");
}

}  // namespace
}  // namespace policy_reuse::testing
