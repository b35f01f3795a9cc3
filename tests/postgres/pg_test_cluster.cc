#include "tests/postgres/pg_test_cluster.h"

#include <unistd.h>

#include <atomic>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <pqxx/pqxx>

namespace policy_reuse::testing {

namespace {

std::string ReadLine(const std::filesystem::path& path) {
  std::ifstream in(path);
  std::string line;
  std::getline(in, line);
  return line;
}

}  // namespace

bool PostgresRequired() {
  const char* ci = std::getenv("CI");
  return ci != nullptr && std::string(ci) == "true";
}

std::optional<std::string> PgClusterUri(std::string* why) {
  const char* env = std::getenv("PR_PG_STATE");
  const std::filesystem::path state = env != nullptr && *env != '\0' ? env : PR_PG_STATE_DIR;
  if (std::filesystem::exists(state / "missing")) {
    *why = ReadLine(state / "missing");
    return std::nullopt;
  }
  const std::string uri = ReadLine(state / "uri");
  if (uri.empty()) {
    *why = "no cluster runs at " + state.string() +
           ": run the test through ctest, which starts one (tests/postgres/pg_cluster.sh start " +
           state.string() + ")";
    return std::nullopt;
  }
  setenv("PGPASSFILE", (state / "pgpass").c_str(), 1);
  return uri;
}

std::unique_ptr<PgDatabase> PgDatabase::Create(const std::string& cluster_uri) {
  static std::atomic<int> counter{0};
  const std::string name =
      "prtest_" + std::to_string(getpid()) + "_" + std::to_string(counter.fetch_add(1));
  pqxx::connection admin(cluster_uri + "/postgres");
  pqxx::nontransaction(admin).exec0("CREATE DATABASE " + name + " STRATEGY FILE_COPY");
  return std::unique_ptr<PgDatabase>(new PgDatabase(cluster_uri, name));
}

PgDatabase::~PgDatabase() {
  try {
    pqxx::connection admin(cluster_uri_ + "/postgres");
    pqxx::nontransaction(admin).exec0("DROP DATABASE IF EXISTS " + name_ + " WITH (FORCE)");
  } catch (const std::exception&) {
    // The cluster is gone (stopped by the test); nothing to drop.
  }
}

void PgDatabase::Exec(const std::string& sql) const {
  pqxx::connection conn(uri_);
  pqxx::nontransaction(conn).exec0(sql);
}

std::string PgDatabase::Query(const std::string& sql) const {
  pqxx::connection conn(uri_);
  const pqxx::result r = pqxx::nontransaction(conn).exec(sql);
  if (r.empty() || r[0][0].is_null()) return "";
  return r[0][0].c_str();
}

}  // namespace policy_reuse::testing
