// The private PostgreSQL cluster of a test run (pg_cluster.sh, started by a
// CTest fixture) and a fresh database on it per test.
#ifndef POLICY_REUSE_TESTS_POSTGRES_PG_TEST_CLUSTER_H_
#define POLICY_REUSE_TESTS_POSTGRES_PG_TEST_CLUSTER_H_

#include <memory>
#include <optional>
#include <string>

namespace policy_reuse::testing {

// The cluster's base URI (postgresql://prtest@127.0.0.1:PORT), with
// PGPASSFILE set for this process and the servers it starts; nullopt with
// the reason in `why` when there is none: PostgreSQL is not installed, or
// the test runs outside CTest, which starts the cluster. The state folder
// is $PR_PG_STATE, or the build's (PR_PG_STATE_DIR).
std::optional<std::string> PgClusterUri(std::string* why);

// Skips the test when no cluster runs, except under CI=true, where a
// missing PostgreSQL fails it. For a test body or SetUp.
#define PR_REQUIRE_POSTGRES(uri_var)                                                \
  std::string uri_var;                                                              \
  {                                                                                 \
    std::string pr_why;                                                             \
    auto pr_uri = ::policy_reuse::testing::PgClusterUri(&pr_why);                   \
    if (!pr_uri) {                                                                  \
      if (::policy_reuse::testing::PostgresRequired()) {                            \
        FAIL() << "CI=true and there is no PostgreSQL to test against: " << pr_why; \
      }                                                                             \
      GTEST_SKIP() << "no PostgreSQL to test against: " << pr_why;                  \
    }                                                                               \
    uri_var = *pr_uri;                                                              \
  }

bool PostgresRequired();

// A database of its own for one test, dropped (with any sessions still on
// it) at destruction.
class PgDatabase {
 public:
  static std::unique_ptr<PgDatabase> Create(const std::string& cluster_uri);
  ~PgDatabase();
  PgDatabase(const PgDatabase&) = delete;
  PgDatabase& operator=(const PgDatabase&) = delete;

  const std::string& uri() const { return uri_; }
  const std::string& name() const { return name_; }
  // Runs SQL on this database in its own session; throws on error.
  void Exec(const std::string& sql) const;
  // The first column of the first row of a query, as text ("" for none).
  std::string Query(const std::string& sql) const;

 private:
  PgDatabase(std::string cluster_uri, std::string name)
      : cluster_uri_(std::move(cluster_uri)),
        name_(std::move(name)),
        uri_(cluster_uri_ + "/" + name_) {}
  std::string cluster_uri_;
  std::string name_;
  std::string uri_;
};

}  // namespace policy_reuse::testing

#endif  // POLICY_REUSE_TESTS_POSTGRES_PG_TEST_CLUSTER_H_
