#include "server/sqlite_store.h"

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <type_traits>
#include <utility>

#include "absl/strings/ascii.h"
#include "absl/strings/match.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "common/office.h"
#include "common/policy_codec.h"
#include "server/events.h"
#include "server/log.h"
#include "server/names.h"
#include "server/store_rows.h"

namespace policy_reuse::server {

using namespace store_rows;  // NOLINT(google-build-using-namespace)

namespace {

// Each entry migrates from version i to i + 1; never edit one that shipped.
constexpr const char* kMigrations[] = {
    R"sql(
CREATE TABLE domains(
  id TEXT PRIMARY KEY,
  builtin INTEGER NOT NULL,
  data BLOB NOT NULL);
CREATE TABLE policies(
  id TEXT PRIMARY KEY,
  domain_id TEXT NOT NULL REFERENCES domains(id),
  goals_key TEXT NOT NULL,
  labels TEXT NOT NULL,
  meta BLOB NOT NULL,
  q_table BLOB NOT NULL,
  checksum INTEGER NOT NULL);
CREATE INDEX policies_by_domain ON policies(domain_id, id);
CREATE TABLE jobs(
  id INTEGER PRIMARY KEY AUTOINCREMENT,
  state INTEGER NOT NULL,
  domain_id TEXT NOT NULL REFERENCES domains(id),
  request_id TEXT UNIQUE,
  data BLOB NOT NULL);
CREATE INDEX jobs_by_state ON jobs(state, id);
CREATE TABLE job_events(
  job_id INTEGER NOT NULL REFERENCES jobs(id) ON DELETE CASCADE,
  seq INTEGER NOT NULL,
  data BLOB NOT NULL,
  PRIMARY KEY(job_id, seq)) WITHOUT ROWID;
)sql",
    // 2: run leases and cancel requests (job_lifecycle.h), reserved policy
    // ids, idempotency fingerprints, candidates of active jobs, checkpoints,
    // and the bytes of rows found damaged. Data fix-ups in MigrateData.
    R"sql(
ALTER TABLE jobs ADD COLUMN owner TEXT;
ALTER TABLE jobs ADD COLUMN generation INTEGER NOT NULL DEFAULT 0;
ALTER TABLE jobs ADD COLUMN cancel_requested INTEGER NOT NULL DEFAULT 0;
ALTER TABLE jobs ADD COLUMN policy_id TEXT;
ALTER TABLE jobs ADD COLUMN request_fingerprint BLOB;
ALTER TABLE jobs ADD COLUMN damaged_data BLOB;
CREATE UNIQUE INDEX jobs_by_policy_id ON jobs(policy_id) WHERE policy_id IS NOT NULL;
CREATE TABLE job_candidates(
  job_id INTEGER NOT NULL REFERENCES jobs(id) ON DELETE CASCADE,
  policy_id TEXT NOT NULL,
  PRIMARY KEY(job_id, policy_id)) WITHOUT ROWID;
CREATE INDEX job_candidates_by_policy ON job_candidates(policy_id);
CREATE TABLE job_checkpoints(
  job_id INTEGER PRIMARY KEY REFERENCES jobs(id) ON DELETE CASCADE,
  sequence INTEGER NOT NULL,
  data BLOB NOT NULL);
)sql",
    // 3: events stored a batch per row (event_batch.h). The rows of schema 2
    // keep their one event each (format 0).
    R"sql(
CREATE TABLE job_event_batches(
  job_id INTEGER NOT NULL REFERENCES jobs(id) ON DELETE CASCADE,
  last_seq INTEGER NOT NULL,
  first_seq INTEGER NOT NULL,
  format INTEGER NOT NULL,
  data BLOB NOT NULL,
  PRIMARY KEY(job_id, last_seq)) WITHOUT ROWID;
INSERT INTO job_event_batches(job_id, last_seq, first_seq, format, data)
  SELECT job_id, seq, seq, 0, data FROM job_events;
DROP TABLE job_events;
)sql",
};
static_assert(std::size(kMigrations) == SqliteStore::kSchemaVersion);

template <typename Message>
absl::StatusOr<Message> ParseBlob(const std::string& bytes, absl::string_view what) {
  Message m;
  if (!m.ParseFromString(bytes)) {
    return absl::DataLossError(absl::StrCat("stored ", what, " does not parse"));
  }
  return m;
}

// Reads the rows of a prepared `SELECT key, blob ... LIMIT page_size + 1` into
// a page: the extra row only tells that another page follows.
// `parse(key, blob)` turns a row into an item.
template <typename Message, typename Parse>
absl::Status ReadPageWith(Statement& stmt, int page_size, const Parse& parse, Page<Message>& page) {
  std::string last;
  for (;;) {
    auto row = stmt.Step();
    if (!row.ok()) return row.status();
    if (!*row) return absl::OkStatus();
    if (static_cast<int>(page.items.size()) == page_size) {
      page.next_key = last;
      return absl::OkStatus();
    }
    last = stmt.ColumnText(0);
    absl::StatusOr<Message> parsed = parse(last, stmt.ColumnBlob(1));
    if (!parsed.ok()) return parsed.status();
    page.items.push_back(*std::move(parsed));
  }
}

template <typename Message>
absl::Status ReadPage(Statement& stmt, int page_size, absl::string_view what, Page<Message>& page) {
  return ReadPageWith(
      stmt, page_size,
      [what](const std::string&, const std::string& blob) {
        return ParseBlob<Message>(blob, what);
      },
      page);
}

// Reads the single blob column of a prepared, bound query for one row;
// `missing` names the resource for NOT_FOUND.
template <typename Message>
absl::StatusOr<Message> ReadOne(Statement& stmt, absl::string_view missing,
                                absl::string_view what) {
  auto row = stmt.Step();
  if (!row.ok()) return row.status();
  if (!*row) return absl::NotFoundError(absl::StrCat(missing, " does not exist"));
  return ParseBlob<Message>(stmt.ColumnBlob(0), what);
}

// Collects the first column of every row of a prepared, bound query.
template <typename Column>
absl::Status ReadColumn(Statement& stmt, std::vector<Column>& out) {
  for (;;) {
    auto row = stmt.Step();
    if (!row.ok()) return row.status();
    if (!*row) return absl::OkStatus();
    if constexpr (std::is_same_v<Column, std::string>) {
      out.push_back(stmt.ColumnText(0));
    } else {
      out.push_back(stmt.ColumnInt(0));
    }
  }
}

// The job that reserved policy id `id`, other than `except_job`, if any.
absl::StatusOr<int64_t> JobReservingPolicy(Connection& db, const std::string& id,
                                           int64_t except_job) {
  auto stmt = db.Prepare("SELECT id FROM jobs WHERE policy_id = ? AND id != ?");
  if (!stmt.ok()) return stmt.status();
  stmt->Bind(1, id).Bind(2, except_job);
  auto row = stmt->Step();
  if (!row.ok()) return row.status();
  return *row ? stmt->ColumnInt(0) : 0;
}

// "job-{n}", or "job-{n}-{k}" with the smallest k free when an older
// database already holds a policy of that name.
absl::StatusOr<std::string> FreeDefaultPolicyId(Connection& db, int64_t job_id) {
  auto taken = db.Prepare("SELECT 1 FROM policies WHERE id = ?");
  if (!taken.ok()) return taken.status();
  std::string id = DefaultPolicyId(job_id);
  for (int k = 1;; ++k) {
    taken->Reset();
    auto row = taken->Bind(1, id).Step();
    if (!row.ok()) return row.status();
    if (!*row) return id;
    id = absl::StrCat(DefaultPolicyId(job_id), "-", k);
  }
}

// Inserts a policy row. `owner_job` is the job learning it (whose
// reservation the id is), or 0 for an import.
absl::Status InsertPolicyRow(Connection& db, const pb::Policy& policy, const std::string& q_binary,
                             int64_t owner_job = 0) {
  const std::string id = policy.name().substr(std::string("policies/").size());
  auto reserved = JobReservingPolicy(db, id, owner_job);
  if (!reserved.ok()) return reserved.status();
  if (*reserved != 0) {
    return absl::AlreadyExistsError(
        absl::StrCat(policy.name(), " is reserved for the policy jobs/", *reserved, " will learn"));
  }
  // The checksum is the store's to compute, from the bytes it stores.
  pb::Policy meta = policy;
  meta.set_checksum(QTableChecksum(q_binary));
  auto stmt = db.Prepare(
      "INSERT INTO policies(id, domain_id, goals_key, labels, meta, q_table, checksum)"
      " VALUES(?, ?, ?, ?, ?, ?, ?)");
  if (!stmt.ok()) return stmt.status();
  absl::Status s = stmt->Bind(1, id)
                       .Bind(2, policy.domain().substr(std::string("domains/").size()))
                       .Bind(3, GoalsKey(policy.task()))
                       .Bind(4, LabelsJson(policy.labels()))
                       .BindBlob(5, meta.SerializeAsString())
                       .BindBlob(6, q_binary)
                       .Bind(7, static_cast<int64_t>(meta.checksum()))
                       .Run();
  if (absl::IsAlreadyExists(s)) {
    return absl::AlreadyExistsError(absl::StrCat(policy.name(), " already exists"));
  }
  return s;
}

}  // namespace

namespace {

// Takes the exclusive lock that says "a prserver has this database open":
// an flock on the database file itself (so every path to it, links
// included, meets the same lock; SQLite's own locks are fcntl locks, which
// are independent), held until the descriptor closes, at exit or death, so a
// crash never leaves it stale. "<path>.lock" records the holder's pid for
// the message a second server prints.
absl::StatusOr<int> LockDatabase(const std::string& path) {
  const int fd = open(path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0600);
  if (fd < 0) {
    return absl::FailedPreconditionError(
        absl::StrCat("cannot open database ", path, ": ", std::strerror(errno)));
  }
  const std::string pid_path = path + ".lock";
  if (flock(fd, LOCK_EX | LOCK_NB) != 0) {
    const int error = errno;
    close(fd);
    if (error == EWOULDBLOCK) {
      std::string holder = "unknown";
      if (std::FILE* f = std::fopen(pid_path.c_str(), "r")) {
        char text[32] = {};
        if (std::fgets(text, sizeof(text), f) != nullptr) {
          holder = std::string(absl::StripAsciiWhitespace(text));
        }
        std::fclose(f);
      }
      return absl::FailedPreconditionError(
          absl::StrCat("database ", path, " is in use by another prserver (pid ", holder,
                       "); two servers on one SQLite file would both run its jobs"));
    }
    return absl::FailedPreconditionError(
        absl::StrCat("cannot lock ", path, ": ", std::strerror(error)));
  }
  if (std::FILE* f = std::fopen(pid_path.c_str(), "w")) {
    std::fprintf(f, "%d\n", static_cast<int>(getpid()));
    std::fclose(f);
  } else {
    LogWarning(absl::StrCat("cannot write the pid into ", pid_path));
  }
  return fd;
}

}  // namespace

SqliteStore::~SqliteStore() {
  {
    absl::MutexLock lock(&write_mu_);
    writer_.reset();
  }
  {
    absl::MutexLock lock(&read_mu_);
    readers_.clear();
  }
  checkpointer_.reset();
  close(lock_fd_);
}

absl::StatusOr<std::unique_ptr<Store>> SqliteStore::Open(const std::string& path,
                                                         const StoreOptions& options) {
  auto lock_fd = LockDatabase(path);
  if (!lock_fd.ok()) return lock_fd.status();
  auto writer = Connection::Open(path, options.sqlite);
  if (!writer.ok()) {
    close(*lock_fd);
    return writer.status();
  }
  auto store =
      std::unique_ptr<SqliteStore>(new SqliteStore(path, options, *lock_fd, *std::move(writer)));
  {
    absl::MutexLock lock(&store->write_mu_);
    auto checkpointer = WalCheckpointer::Start(path, *store->writer_, options.sqlite);
    if (!checkpointer.ok()) return checkpointer.status();
    store->checkpointer_ = *std::move(checkpointer);
    if (auto s = store->Migrate(); !s.ok()) return s;
  }
  if (auto s = store->EnsureOfficeDomain(); !s.ok()) return s;
  return store;
}

namespace {

// The parts of a migration SQL cannot do, run in its transaction.
absl::Status MigrateData(Connection& db, int to_version) {
  if (to_version != 2) return absl::OkStatus();
  // Checksums were the CRC of the whole encoding (the same residue for every
  // table); they become QTableChecksum, in the column and in the metadata.
  std::vector<std::pair<std::string, std::string>> policies;  // id, new meta
  std::vector<uint32_t> checksums;
  {
    auto stmt = db.Prepare("SELECT id, meta, q_table FROM policies");
    if (!stmt.ok()) return stmt.status();
    for (;;) {
      auto row = stmt->Step();
      if (!row.ok()) return row.status();
      if (!*row) break;
      pb::Policy meta;
      const uint32_t checksum = QTableChecksum(stmt->ColumnBlob(2));
      std::string bytes = stmt->ColumnBlob(1);
      // Damaged metadata keeps its bytes for a person to look at.
      if (meta.ParseFromString(bytes)) {
        meta.set_checksum(checksum);
        bytes = meta.SerializeAsString();
      }
      policies.emplace_back(stmt->ColumnText(0), std::move(bytes));
      checksums.push_back(checksum);
    }
  }
  auto update = db.Prepare("UPDATE policies SET meta = ?, checksum = ? WHERE id = ?");
  if (!update.ok()) return update.status();
  for (size_t i = 0; i < policies.size(); ++i) {
    update->Reset();
    absl::Status s = update->BindBlob(1, policies[i].second)
                         .Bind(2, static_cast<int64_t>(checksums[i]))
                         .Bind(3, policies[i].first)
                         .Run();
    if (!s.ok()) return s;
  }
  // Active jobs: their candidates, so they cannot be deleted from under
  // them, and the id of the policy they will learn (v1 named it "job-{n}"
  // only at the end), reserved.
  auto jobs = db.Prepare("SELECT id, data FROM jobs WHERE state IN (1, 2)");
  if (!jobs.ok()) return jobs.status();
  auto insert = db.Prepare("INSERT OR IGNORE INTO job_candidates(job_id, policy_id) VALUES(?, ?)");
  if (!insert.ok()) return insert.status();
  auto reserve = db.Prepare("UPDATE jobs SET data = ?, policy_id = ? WHERE id = ?");
  if (!reserve.ok()) return reserve.status();
  for (;;) {
    auto row = jobs->Step();
    if (!row.ok()) return row.status();
    if (!*row) break;
    pb::Job job;
    if (!job.ParseFromString(jobs->ColumnBlob(1))) continue;
    const int64_t job_id = jobs->ColumnInt(0);
    if (!job.spec().skip_library()) {
      if (job.spec().policy_id().empty()) {
        auto free_id = FreeDefaultPolicyId(db, job_id);
        if (!free_id.ok()) return free_id.status();
        job.mutable_spec()->set_policy_id(*free_id);
      }
      reserve->Reset();
      absl::Status s = reserve->BindBlob(1, job.SerializeAsString())
                           .Bind(2, job.spec().policy_id())
                           .Bind(3, job_id)
                           .Run();
      if (!s.ok()) return s;
    }
    for (const std::string& name : job.spec().candidate_policies()) {
      insert->Reset();
      absl::Status s = insert->Bind(1, jobs->ColumnInt(0))
                           .Bind(2, name.substr(std::string("policies/").size()))
                           .Run();
      if (!s.ok()) return s;
    }
  }
  return absl::OkStatus();
}

}  // namespace

absl::Status SqliteStore::Migrate() {
  int version = 0;
  {
    // Finalized before migrating: an open statement would keep a table
    // from being dropped.
    auto version_stmt = writer_->Prepare("PRAGMA user_version");
    if (!version_stmt.ok()) return version_stmt.status();
    auto row = version_stmt->Step();
    if (!row.ok()) return row.status();
    version = static_cast<int>(version_stmt->ColumnInt(0));
  }
  if (version > kSchemaVersion) {
    return absl::FailedPreconditionError(absl::StrCat("database ", path_, " has schema version ",
                                                      version, "; this prserver knows up to ",
                                                      kSchemaVersion, ". Upgrade prserver."));
  }
  for (int v = version; v < kSchemaVersion; ++v) {
    if (auto s = writer_->Exec("BEGIN IMMEDIATE"); !s.ok()) return s;
    absl::Status s = writer_->Exec(kMigrations[v]);
    if (s.ok()) s = MigrateData(*writer_, v + 1);
    if (s.ok()) s = writer_->Exec(absl::StrCat("PRAGMA user_version = ", v + 1));
    if (!s.ok()) {
      (void)writer_->Exec("ROLLBACK");
      return absl::Status(s.code(), absl::StrCat("migrating to schema ", v + 1, ": ", s.message()));
    }
    if (auto c = writer_->Exec("COMMIT"); !c.ok()) return c;
  }
  return absl::OkStatus();
}

absl::Status SqliteStore::EnsureOfficeDomain() {
  const pb::Domain office = OfficeDomain();
  return Write([&](Connection& db) -> absl::Status {
    auto stmt =
        db.Prepare("INSERT OR IGNORE INTO domains(id, builtin, data) VALUES('office', 1, ?)");
    if (!stmt.ok()) return stmt.status();
    return stmt->BindBlob(1, office.SerializeAsString()).Run();
  });
}

absl::Status SqliteStore::Write(const std::function<absl::Status(Connection&)>& body) {
  absl::MutexLock lock(&write_mu_);
  if (auto s = writer_->Exec("BEGIN IMMEDIATE"); !s.ok()) return s;
  absl::Status s = body(*writer_);
  if (s.ok()) s = writer_->Exec("COMMIT");
  if (!s.ok()) (void)writer_->Exec("ROLLBACK");
  return s;
}

absl::Status SqliteStore::Read(const std::function<absl::Status(Connection&)>& body) {
  std::unique_ptr<Connection> conn;
  {
    absl::MutexLock lock(&read_mu_);
    const auto available = [this]() ABSL_EXCLUSIVE_LOCKS_REQUIRED(read_mu_) {
      return !readers_.empty() || open_readers_ < options_.max_readers;
    };
    read_mu_.Await(absl::Condition(&available));
    if (!readers_.empty()) {
      conn = std::move(readers_.back());
      readers_.pop_back();
    } else {
      ++open_readers_;  // Reserved; opened below, outside the lock.
    }
  }
  if (conn == nullptr) {
    auto opened = Connection::Open(path_, options_.sqlite);
    if (!opened.ok()) {
      absl::MutexLock lock(&read_mu_);
      --open_readers_;
      return opened.status();
    }
    conn = *std::move(opened);
  }
  absl::Status s = body(*conn);
  absl::MutexLock lock(&read_mu_);
  readers_.push_back(std::move(conn));
  return s;
}

// --- Domains ---

absl::Status SqliteStore::CreateDomain(const pb::Domain& domain) {
  const std::string id = domain.name().substr(std::string("domains/").size());
  return Write([&](Connection& db) -> absl::Status {
    auto stmt = db.Prepare("INSERT INTO domains(id, builtin, data) VALUES(?, 0, ?)");
    if (!stmt.ok()) return stmt.status();
    absl::Status s = stmt->Bind(1, id).BindBlob(2, domain.SerializeAsString()).Run();
    if (absl::IsAlreadyExists(s)) {
      return absl::AlreadyExistsError(absl::StrCat(domain.name(), " already exists"));
    }
    return s;
  });
}

absl::StatusOr<pb::Domain> SqliteStore::GetDomain(const std::string& id) {
  pb::Domain domain;
  absl::Status s = Read([&](Connection& db) -> absl::Status {
    auto stmt = db.Prepare("SELECT data FROM domains WHERE id = ?");
    if (!stmt.ok()) return stmt.status();
    stmt->Bind(1, id);
    auto one = ReadOne<pb::Domain>(*stmt, absl::StrCat("domains/", id), "domain");
    if (!one.ok()) return one.status();
    domain = *std::move(one);
    return absl::OkStatus();
  });
  if (!s.ok()) return s;
  return domain;
}

absl::StatusOr<Page<pb::Domain>> SqliteStore::ListDomains(int page_size, const std::string& after) {
  Page<pb::Domain> page;
  absl::Status s = Read([&](Connection& db) -> absl::Status {
    auto stmt = db.Prepare("SELECT id, data FROM domains WHERE id > ? ORDER BY id LIMIT ?");
    if (!stmt.ok()) return stmt.status();
    stmt->Bind(1, after).Bind(2, static_cast<int64_t>(page_size) + 1);
    return ReadPage(*stmt, page_size, "domain", page);
  });
  if (!s.ok()) return s;
  return page;
}

absl::Status SqliteStore::DeleteDomain(const std::string& id) {
  return Write([&](Connection& db) -> absl::Status {
    auto find = db.Prepare("SELECT builtin FROM domains WHERE id = ?");
    if (!find.ok()) return find.status();
    find->Bind(1, id);
    auto row = find->Step();
    if (!row.ok()) return row.status();
    if (!*row) return absl::NotFoundError(absl::StrCat("domains/", id, " does not exist"));
    if (find->ColumnInt(0) != 0) {
      return absl::FailedPreconditionError(
          absl::StrCat("domains/", id, " is built in and cannot be deleted"));
    }
    for (const char* table : {"policies", "jobs"}) {
      auto count = db.Prepare(absl::StrCat("SELECT COUNT(*) FROM ", table, " WHERE domain_id = ?"));
      if (!count.ok()) return count.status();
      count->Bind(1, id);
      if (auto r = count->Step(); !r.ok()) return r.status();
      if (const int64_t n = count->ColumnInt(0); n > 0) {
        return absl::FailedPreconditionError(
            absl::StrCat("domains/", id, " is used by ", n, " ", table, "; delete them first"));
      }
    }
    auto del = db.Prepare("DELETE FROM domains WHERE id = ?");
    if (!del.ok()) return del.status();
    return del->Bind(1, id).Run();
  });
}

// --- Policies ---

absl::Status SqliteStore::InsertPolicy(const pb::Policy& policy, const std::string& q_binary) {
  if (absl::StartsWith(policy.name(), absl::StrCat("policies/", kJobPolicyPrefix))) {
    return absl::InvalidArgumentError(
        absl::StrCat("policy_id: ids starting with '", kJobPolicyPrefix,
                     "' are kept for the policies jobs learn; choose another"));
  }
  return Write([&](Connection& db) { return InsertPolicyRow(db, policy, q_binary); });
}

absl::StatusOr<pb::Policy> SqliteStore::GetPolicy(const std::string& id) {
  pb::Policy policy;
  absl::Status s = Read([&](Connection& db) -> absl::Status {
    auto stmt = db.Prepare("SELECT meta FROM policies WHERE id = ?");
    if (!stmt.ok()) return stmt.status();
    stmt->Bind(1, id);
    auto one = ReadOne<pb::Policy>(*stmt, absl::StrCat("policies/", id), "policy");
    if (!one.ok()) return one.status();
    policy = *std::move(one);
    return absl::OkStatus();
  });
  if (!s.ok()) return s;
  return policy;
}

absl::StatusOr<std::vector<std::optional<pb::Policy>>> SqliteStore::FindPolicies(
    const std::vector<std::string>& ids) {
  std::vector<std::optional<pb::Policy>> found;
  if (ids.empty()) return found;
  absl::Status s = Read([&](Connection& db) -> absl::Status {
    // One text for any number of ids, so the connection's statement cache
    // holds it once.
    auto stmt =
        db.Prepare("SELECT id, meta FROM policies WHERE id IN (SELECT value FROM json_each(?))");
    if (!stmt.ok()) return stmt.status();
    stmt->Bind(1, JsonArray(ids));
    PolicyRows rows(ids);
    for (;;) {
      auto row = stmt->Step();
      if (!row.ok()) return row.status();
      if (!*row) break;
      if (auto s = rows.Add(stmt->ColumnText(0), stmt->ColumnBlob(1)); !s.ok()) return s;
    }
    found = rows.InOrder();
    return absl::OkStatus();
  });
  if (!s.ok()) return s;
  return found;
}

absl::StatusOr<std::string> SqliteStore::GetPolicyTable(const std::string& id) {
  std::string bytes;
  absl::Status s = Read([&](Connection& db) -> absl::Status {
    auto stmt = db.Prepare("SELECT q_table, checksum FROM policies WHERE id = ?");
    if (!stmt.ok()) return stmt.status();
    stmt->Bind(1, id);
    auto row = stmt->Step();
    if (!row.ok()) return row.status();
    if (!*row) return absl::NotFoundError(absl::StrCat("policies/", id, " does not exist"));
    bytes = stmt->ColumnBlob(0);
    if (QTableChecksum(bytes) != static_cast<uint32_t>(stmt->ColumnInt(1))) {
      return absl::DataLossError(
          absl::StrCat("stored Q table of policies/", id, " fails its checksum"));
    }
    return absl::OkStatus();
  });
  if (!s.ok()) return s;
  return bytes;
}

absl::StatusOr<Page<pb::Policy>> SqliteStore::ListPolicies(const PolicyFilter& filter,
                                                           int page_size,
                                                           const std::string& after) {
  std::string sql = "SELECT id, meta FROM policies WHERE id > ?";
  if (!filter.domain_id.empty()) sql += " AND domain_id = ?";
  if (!filter.goals_key.empty()) sql += " AND goals_key = ?";
  for (size_t i = 0; i < filter.labels.size(); ++i) sql += " AND json_extract(labels, ?) = ?";
  sql += " ORDER BY id LIMIT ?";
  Page<pb::Policy> page;
  absl::Status s = Read([&](Connection& db) -> absl::Status {
    auto stmt = db.Prepare(sql);
    if (!stmt.ok()) return stmt.status();
    int i = 1;
    stmt->Bind(i++, after);
    if (!filter.domain_id.empty()) stmt->Bind(i++, filter.domain_id);
    if (!filter.goals_key.empty()) stmt->Bind(i++, filter.goals_key);
    for (const auto& [k, v] : filter.labels) {
      stmt->Bind(i++, absl::StrCat("$.\"", k, "\""));
      stmt->Bind(i++, v);
    }
    stmt->Bind(i++, static_cast<int64_t>(page_size) + 1);
    return ReadPage(*stmt, page_size, "policy", page);
  });
  if (!s.ok()) return s;
  return page;
}

absl::Status SqliteStore::DeletePolicy(const std::string& id) {
  return Write([&](Connection& db) -> absl::Status {
    auto user = db.Prepare(
        "SELECT j.id, j.state FROM job_candidates c JOIN jobs j ON j.id = c.job_id"
        " WHERE c.policy_id = ? AND j.state IN (1, 2) ORDER BY j.id LIMIT 1");
    if (!user.ok()) return user.status();
    user->Bind(1, id);
    auto used = user->Step();
    if (!used.ok()) return used.status();
    if (*used) {
      return absl::FailedPreconditionError(absl::StrCat(
          "policies/", id, " is a candidate of jobs/", user->ColumnInt(0), ", which is ",
          pb::JobState_Name(static_cast<pb::JobState>(user->ColumnInt(1))),
          "; cancel the job or wait for it to end"));
    }
    auto stmt = db.Prepare("DELETE FROM policies WHERE id = ?");
    if (!stmt.ok()) return stmt.status();
    if (auto s = stmt->Bind(1, id).Run(); !s.ok()) return s;
    if (db.Changes() == 0)
      return absl::NotFoundError(absl::StrCat("policies/", id, " does not exist"));
    return absl::OkStatus();
  });
}

absl::StatusOr<std::vector<std::string>> SqliteStore::PolicyIdsOfDomain(
    const std::string& domain_id) {
  std::vector<std::string> ids;
  absl::Status s = Read([&](Connection& db) -> absl::Status {
    auto stmt = db.Prepare("SELECT id FROM policies WHERE domain_id = ? ORDER BY id");
    if (!stmt.ok()) return stmt.status();
    stmt->Bind(1, domain_id);
    return ReadColumn(*stmt, ids);
  });
  if (!s.ok()) return s;
  return ids;
}

// --- Jobs ---

namespace {

absl::Status InsertEvents(Connection& db, int64_t job_id, const EventBatch& events) {
  if (events.empty()) return absl::OkStatus();
  auto stmt = db.Prepare(
      "INSERT INTO job_event_batches(job_id, last_seq, first_seq, format, data) "
      "VALUES(?, ?, ?, ?, ?)");
  if (!stmt.ok()) return stmt.status();
  return stmt->Bind(1, job_id)
      .Bind(2, events.last_sequence())
      .Bind(3, events.first_sequence())
      .Bind(4, int64_t{kBatch})
      .BindBlob(5, events.Encode())
      .Run();
}

absl::Status InsertEvents(Connection& db, int64_t job_id, const std::vector<pb::JobEvent>& events) {
  auto batch = EventBatch::Of(events);
  if (!batch.ok()) return absl::InternalError(batch.status().message());
  return InsertEvents(db, job_id, *batch);
}

absl::StatusOr<JobRow> ReadJobRow(Connection& db, int64_t id) {
  auto stmt = db.Prepare(
      "SELECT state, COALESCE(owner, ''), generation, cancel_requested, data FROM jobs"
      " WHERE id = ?");
  if (!stmt.ok()) return stmt.status();
  stmt->Bind(1, id);
  auto row = stmt->Step();
  if (!row.ok()) return row.status();
  if (!*row) return absl::NotFoundError(absl::StrCat(JobName(id), " does not exist"));
  return JobRow{static_cast<pb::JobState>(stmt->ColumnInt(0)), stmt->ColumnText(1),
                stmt->ColumnInt(2), stmt->ColumnInt(3) != 0, stmt->ColumnBlob(4)};
}

// Writes the job row for `transition`: conditional on the current state
// being one the transition starts from (and, with a lease, on the lease),
// so that a write which lost a race changes nothing.
absl::Status WriteJobRow(Connection& db, JobTransition transition, int64_t id, const pb::Job& job,
                         const JobLease* lease) {
  std::string sql = absl::StrCat("UPDATE jobs SET state = ?, data = ? WHERE id = ? AND state IN ",
                                 FromStatesSql(transition));
  if (lease != nullptr) sql += " AND owner = ? AND generation = ?";
  auto stmt = db.Prepare(sql);
  if (!stmt.ok()) return stmt.status();
  stmt->Bind(1, static_cast<int64_t>(job.state())).BindBlob(2, job.SerializeAsString()).Bind(3, id);
  if (lease != nullptr) stmt->Bind(4, lease->owner).Bind(5, lease->generation);
  if (auto s = stmt->Run(); !s.ok()) return s;
  if (db.Changes() != 1) {
    return absl::AbortedError(absl::StrCat(job.name(), " changed under this ",
                                           RuleOf(transition).name, "; nothing was written"));
  }
  return absl::OkStatus();
}

// The job submitted with `request_id`, and its fingerprint; NOT_FOUND.
absl::StatusOr<std::pair<pb::Job, std::string>> JobOfRequest(Connection& db,
                                                             const std::string& request_id) {
  auto find = db.Prepare(
      "SELECT id, data, COALESCE(request_fingerprint, x'') FROM jobs WHERE request_id = ?");
  if (!find.ok()) return find.status();
  find->Bind(1, request_id);
  auto row = find->Step();
  if (!row.ok()) return row.status();
  if (!*row) return absl::NotFoundError("no job has this request_id");
  return std::pair{ParseJobRow(find->ColumnInt(0), find->ColumnBlob(1)), find->ColumnBlob(2)};
}

// What an ended job no longer needs: its checkpoint, its hold on its
// candidates and on its policy id.
absl::Status ReleaseJobResources(Connection& db, int64_t id) {
  for (const char* sql : {"DELETE FROM job_checkpoints WHERE job_id = ?",
                          "DELETE FROM job_candidates WHERE job_id = ?",
                          "UPDATE jobs SET policy_id = NULL WHERE id = ?"}) {
    auto stmt = db.Prepare(sql);
    if (!stmt.ok()) return stmt.status();
    if (auto s = stmt->Bind(1, id).Run(); !s.ok()) return s;
  }
  return absl::OkStatus();
}

// The sequence of a job's last stored event, 0 when it has none.
absl::StatusOr<int64_t> StoredLastSequence(Connection& db, int64_t id) {
  auto stmt =
      db.Prepare("SELECT COALESCE(MAX(last_seq), 0) FROM job_event_batches WHERE job_id = ?");
  if (!stmt.ok()) return stmt.status();
  stmt->Bind(1, id);
  if (auto r = stmt->Step(); !r.ok()) return r.status();
  return stmt->ColumnInt(0);
}

// Ids of the jobs in `state`, in id order.
absl::StatusOr<std::vector<int64_t>> IdsInState(Connection& db, pb::JobState state) {
  std::vector<int64_t> ids;
  auto stmt = db.Prepare("SELECT id FROM jobs WHERE state = ? ORDER BY id");
  if (!stmt.ok()) return stmt.status();
  stmt->Bind(1, static_cast<int64_t>(state));
  if (auto s = ReadColumn(*stmt, ids); !s.ok()) return s;
  return ids;
}

// The terminal event of a job ended outside its run (cancel, recovery):
// numbered after everything stored, with the row updated to say so.
absl::StatusOr<pb::JobEvent> EndEvent(Connection& db, pb::Job& job, int64_t id, pb::JobState state,
                                      absl::string_view reason) {
  auto last = StoredLastSequence(db, id);
  if (!last.ok()) return last.status();
  job.set_state(state);
  *job.mutable_end_time() = Now();
  pb::JobEvent event = StateEvent(state, reason);
  event.set_job(job.name());
  event.set_sequence(*last + 1);
  job.set_last_sequence(event.sequence());
  return event;
}

}  // namespace

absl::StatusOr<pb::Job> SqliteStore::InsertJob(NewJob in, bool* existed) {
  *existed = false;
  pb::Job& job = in.job;
  absl::Status s = Write([&](Connection& db) -> absl::Status {
    if (!in.request_id.empty()) {
      auto earlier = JobOfRequest(db, in.request_id);
      if (earlier.ok()) {
        if (auto c = CheckFingerprint(earlier->first, earlier->second, in.request_id,
                                      in.request_fingerprint);
            !c.ok()) {
          return c;
        }
        job = earlier->first;
        *existed = true;
        return absl::OkStatus();
      }
      if (!absl::IsNotFound(earlier.status())) return earlier.status();
    }
    const std::string explicit_id = job.spec().policy_id();
    if (!job.spec().skip_library() && !explicit_id.empty()) {
      if (absl::StartsWith(explicit_id, kJobPolicyPrefix)) {
        return absl::InvalidArgumentError(
            absl::StrCat("spec.policy_id: ids starting with '", kJobPolicyPrefix,
                         "' are kept for the policies jobs learn by default; choose another"));
      }
      auto taken = db.Prepare("SELECT 1 FROM policies WHERE id = ?");
      if (!taken.ok()) return taken.status();
      taken->Bind(1, explicit_id);
      auto row = taken->Step();
      if (!row.ok()) return row.status();
      if (*row) {
        return absl::AlreadyExistsError(
            absl::StrCat("spec.policy_id: policies/", explicit_id, " already exists"));
      }
      auto reserved = JobReservingPolicy(db, explicit_id, 0);
      if (!reserved.ok()) return reserved.status();
      if (*reserved != 0) {
        return absl::AlreadyExistsError(absl::StrCat("spec.policy_id: policies/", explicit_id,
                                                     " is reserved for the policy jobs/", *reserved,
                                                     " will learn"));
      }
    }
    auto stmt = db.Prepare(
        "INSERT INTO jobs(state, domain_id, request_id, request_fingerprint, data)"
        " VALUES(?, ?, ?, ?, x'')");
    if (!stmt.ok()) return stmt.status();
    stmt->Bind(1, static_cast<int64_t>(job.state()))
        .Bind(2, job.spec().domain().substr(std::string("domains/").size()));
    if (in.request_id.empty()) {
      stmt->BindNull(3).BindNull(4);
    } else {
      stmt->Bind(3, in.request_id).BindBlob(4, in.request_fingerprint);
    }
    if (auto r = stmt->Run(); !r.ok()) return r;
    const int64_t id = db.LastInsertRowId();
    job.set_name(JobName(id));
    job.set_last_sequence(in.first_event.sequence());
    if (!job.spec().skip_library() && explicit_id.empty()) {
      // A database from before reserved ids may hold an imported "job-{n}".
      auto free_id = FreeDefaultPolicyId(db, id);
      if (!free_id.ok()) return free_id.status();
      job.mutable_spec()->set_policy_id(*free_id);
    }
    auto update = db.Prepare("UPDATE jobs SET data = ?, policy_id = ? WHERE id = ?");
    if (!update.ok()) return update.status();
    update->BindBlob(1, job.SerializeAsString());
    if (job.spec().skip_library()) {
      update->BindNull(2);
    } else {
      update->Bind(2, job.spec().policy_id());
    }
    if (auto r = update->Bind(3, id).Run(); !r.ok()) return r;
    auto candidate = db.Prepare("INSERT INTO job_candidates(job_id, policy_id) VALUES(?, ?)");
    if (!candidate.ok()) return candidate.status();
    auto exists = db.Prepare("SELECT 1 FROM policies WHERE id = ?");
    if (!exists.ok()) return exists.status();
    for (int i = 0; i < job.spec().candidate_policies_size(); ++i) {
      const std::string& name = job.spec().candidate_policies(i);
      const std::string policy_id = name.substr(std::string("policies/").size());
      // Checked again here, atomically with the insert: a delete may have
      // come between validation and now.
      exists->Reset();
      auto found = exists->Bind(1, policy_id).Step();
      if (!found.ok()) return found.status();
      if (!*found) {
        return absl::NotFoundError(
            absl::StrCat("spec.candidate_policies[", i, "]: ", name, " does not exist"));
      }
      candidate->Reset();
      if (absl::Status r = candidate->Bind(1, id).Bind(2, policy_id).Run(); !r.ok()) return r;
    }
    pb::JobEvent event = in.first_event;
    event.set_job(job.name());
    return InsertEvents(db, id, {event});
  });
  if (!s.ok()) return s;
  return job;
}

absl::StatusOr<pb::Job> SqliteStore::FindJobByRequestId(const std::string& request_id,
                                                        const std::string& request_fingerprint) {
  pb::Job job;
  absl::Status s = Read([&](Connection& db) -> absl::Status {
    auto earlier = JobOfRequest(db, request_id);
    if (!earlier.ok()) return earlier.status();
    job = earlier->first;
    return CheckFingerprint(earlier->first, earlier->second, request_id, request_fingerprint);
  });
  if (!s.ok()) return s;
  return job;
}

absl::StatusOr<pb::Job> SqliteStore::GetJob(int64_t id) {
  pb::Job job;
  absl::Status s = Read([&](Connection& db) -> absl::Status {
    auto stmt = db.Prepare("SELECT data FROM jobs WHERE id = ?");
    if (!stmt.ok()) return stmt.status();
    stmt->Bind(1, id);
    auto row = stmt->Step();
    if (!row.ok()) return row.status();
    if (!*row) return absl::NotFoundError(absl::StrCat(JobName(id), " does not exist"));
    job = ParseJobRow(id, stmt->ColumnBlob(0));
    return absl::OkStatus();
  });
  if (!s.ok()) return s;
  return job;
}

absl::StatusOr<Page<pb::Job>> SqliteStore::ListJobs(pb::JobState state, int page_size,
                                                    const std::string& after) {
  int64_t after_id = 0;
  if (!after.empty() && !absl::SimpleAtoi(after, &after_id)) {
    return absl::InvalidArgumentError("page_token is not valid");
  }
  std::string sql = "SELECT id, data FROM jobs WHERE id > ?";
  if (state != pb::JOB_STATE_UNSPECIFIED) sql += " AND state = ?";
  sql += " ORDER BY id LIMIT ?";
  Page<pb::Job> page;
  absl::Status s = Read([&](Connection& db) -> absl::Status {
    auto stmt = db.Prepare(sql);
    if (!stmt.ok()) return stmt.status();
    int i = 1;
    stmt->Bind(i++, after_id);
    if (state != pb::JOB_STATE_UNSPECIFIED) stmt->Bind(i++, static_cast<int64_t>(state));
    stmt->Bind(i++, static_cast<int64_t>(page_size) + 1);
    return ReadPageWith(
        *stmt, page_size,
        [](const std::string& key, const std::string& blob) -> absl::StatusOr<pb::Job> {
          int64_t id = 0;
          (void)absl::SimpleAtoi(key, &id);
          return ParseJobRow(id, blob);
        },
        page);
  });
  if (!s.ok()) return s;
  return page;
}

absl::StatusOr<std::vector<int64_t>> SqliteStore::JobIdsInState(pb::JobState state) {
  std::vector<int64_t> ids;
  absl::Status s = Read([&](Connection& db) -> absl::Status {
    auto found = IdsInState(db, state);
    if (!found.ok()) return found.status();
    ids = *std::move(found);
    return absl::OkStatus();
  });
  if (!s.ok()) return s;
  return ids;
}

absl::StatusOr<int64_t> SqliteStore::CountActiveJobs() {
  int64_t n = 0;
  absl::Status s = Read([&](Connection& db) -> absl::Status {
    auto count = db.Prepare("SELECT COUNT(*) FROM jobs WHERE state IN (?, ?)");
    if (!count.ok()) return count.status();
    count->Bind(1, static_cast<int64_t>(pb::JOB_STATE_QUEUED))
        .Bind(2, static_cast<int64_t>(pb::JOB_STATE_RUNNING));
    if (auto r = count->Step(); !r.ok()) return r.status();
    n = count->ColumnInt(0);
    return absl::OkStatus();
  });
  if (!s.ok()) return s;
  return n;
}

namespace {

// data loss: ends a job whose row does not parse FAILED, keeping the bytes
// found in damaged_data for a person to look at.
absl::Status MarkDamaged(Connection& db, int64_t id, const JobRow& row) {
  if (auto s = Guard(JobTransition::kDataLoss, row, pb::JOB_STATE_FAILED, JobName(id)); !s.ok())
    return s;
  pb::Job job = DamagedJob(id);
  auto event = EndEvent(db, job, id, pb::JOB_STATE_FAILED,
                        absl::StrCat(kDataLossPrefix, job.error().message()));
  if (!event.ok()) return event.status();
  auto keep = db.Prepare("UPDATE jobs SET damaged_data = data WHERE id = ?");
  if (!keep.ok()) return keep.status();
  if (auto s = keep->Bind(1, id).Run(); !s.ok()) return s;
  if (auto s = WriteJobRow(db, JobTransition::kDataLoss, id, job, nullptr); !s.ok()) return s;
  if (auto s = ReleaseJobResources(db, id); !s.ok()) return s;
  LogError(
      absl::StrCat(job.name(), ": ", kDataLossPrefix, job.error().message(), "; marked FAILED"));
  return InsertEvents(db, id, {*event});
}

}  // namespace

namespace {

// claim, inside a write transaction: `id` QUEUED -> RUNNING for `owner`.
// A row that does not parse is marked FAILED instead (`*damaged`).
absl::Status ClaimInTransaction(Connection& db, int64_t id, const std::string& owner,
                                Store::ClaimedJob* claimed, bool* damaged) {
  auto row = ReadJobRow(db, id);
  if (!row.ok()) return row.status();
  if (auto g = Guard(JobTransition::kClaim, *row, pb::JOB_STATE_RUNNING, JobName(id)); !g.ok())
    return g;
  pb::Job job;
  if (!ParseJobData(id, row->data, &job)) {
    *damaged = true;
    return MarkDamaged(db, id, *row);
  }
  claimed->lease = {owner, row->generation + 1};
  auto lease = db.Prepare("UPDATE jobs SET owner = ?, generation = ? WHERE id = ?");
  if (!lease.ok()) return lease.status();
  if (auto r = lease->Bind(1, owner).Bind(2, claimed->lease.generation).Bind(3, id).Run();
      !r.ok()) {
    return r;
  }
  const std::vector<pb::JobEvent> events = StartRun(job);
  if (auto w = WriteJobRow(db, JobTransition::kClaim, id, job, &claimed->lease); !w.ok()) return w;
  if (auto e = InsertEvents(db, id, events); !e.ok()) return e;
  auto checkpoint = db.Prepare("SELECT data FROM job_checkpoints WHERE job_id = ?");
  if (!checkpoint.ok()) return checkpoint.status();
  checkpoint->Bind(1, id);
  auto found = checkpoint->Step();
  if (!found.ok()) return found.status();
  if (*found) claimed->checkpoint = checkpoint->ColumnBlob(0);
  auto last = StoredLastSequence(db, id);
  if (!last.ok()) return last.status();
  claimed->last_sequence = *last;
  claimed->job = std::move(job);
  return absl::OkStatus();
}

}  // namespace

absl::StatusOr<Store::ClaimedJob> SqliteStore::ClaimJob(int64_t id, const std::string& owner) {
  ClaimedJob claimed;
  bool damaged = false;
  absl::Status s =
      Write([&](Connection& db) { return ClaimInTransaction(db, id, owner, &claimed, &damaged); });
  if (!s.ok()) return s;
  if (damaged) return absl::DataLossError(absl::StrCat(JobName(id), " does not parse"));
  return claimed;
}

absl::StatusOr<std::optional<Store::ClaimedJob>> SqliteStore::ClaimNextJob(
    const std::string& owner) {
  std::optional<ClaimedJob> claimed;
  absl::Status s = Write([&](Connection& db) -> absl::Status {
    claimed.reset();
    // One writer at a time: the oldest QUEUED job is this claim's. A row
    // that does not parse is marked FAILED, and the next one tried.
    for (;;) {
      auto next = db.Prepare("SELECT id FROM jobs WHERE state = ? ORDER BY id LIMIT 1");
      if (!next.ok()) return next.status();
      auto row = next->Bind(1, static_cast<int64_t>(pb::JOB_STATE_QUEUED)).Step();
      if (!row.ok()) return row.status();
      if (!*row) return absl::OkStatus();
      const int64_t id = next->ColumnInt(0);
      ClaimedJob job;
      bool damaged = false;
      if (auto c = ClaimInTransaction(db, id, owner, &job, &damaged); !c.ok()) return c;
      if (!damaged) {
        claimed = std::move(job);
        return absl::OkStatus();
      }
    }
  });
  if (!s.ok()) return s;
  return claimed;
}

absl::StatusOr<bool> SqliteStore::RecordProgress(const pb::Job& job, const JobLease& lease,
                                                 const EventBatch& events,
                                                 const std::string* checkpoint,
                                                 int64_t checkpoint_sequence) {
  auto id = JobIdFromName(job.name());
  if (!id.ok()) return id.status();
  bool cancel_requested = false;
  absl::Status s = Write([&](Connection& db) -> absl::Status {
    auto row = ReadJobRow(db, *id);
    if (!row.ok()) return row.status();
    if (auto l = CheckLease(*row, lease, job.name()); !l.ok()) return l;
    if (auto g = Guard(JobTransition::kProgress, *row, job.state(), job.name()); !g.ok()) return g;
    cancel_requested = row->cancel_requested;
    if (auto w = WriteJobRow(db, JobTransition::kProgress, *id, job, &lease); !w.ok()) return w;
    if (auto e = InsertEvents(db, *id, events); !e.ok()) return e;
    if (checkpoint == nullptr) return absl::OkStatus();
    auto save = db.Prepare(
        "INSERT OR REPLACE INTO job_checkpoints(job_id, sequence, data) VALUES(?, ?, ?)");
    if (!save.ok()) return save.status();
    return save->Bind(1, *id).Bind(2, checkpoint_sequence).BindBlob(3, *checkpoint).Run();
  });
  if (!s.ok()) return s;
  return cancel_requested;
}

absl::Status SqliteStore::FinishJob(const pb::Job& job, const JobLease& lease,
                                    const EventBatch& events, const pb::Policy* policy,
                                    const std::string* q_binary) {
  auto id = JobIdFromName(job.name());
  if (!id.ok()) return id.status();
  return Write([&](Connection& db) -> absl::Status {
    auto row = ReadJobRow(db, *id);
    if (!row.ok()) return row.status();
    if (auto l = CheckLease(*row, lease, job.name()); !l.ok()) return l;
    if (auto g = Guard(JobTransition::kFinish, *row, job.state(), job.name()); !g.ok()) return g;
    if (job.state() != pb::JOB_STATE_CANCELLED && row->cancel_requested) {
      return absl::CancelledError(absl::StrCat(job.name(), " was cancelled before it could end"));
    }
    if (auto w = WriteJobRow(db, JobTransition::kFinish, *id, job, &lease); !w.ok()) return w;
    if (auto e = InsertEvents(db, *id, events); !e.ok()) return e;
    if (policy != nullptr) {
      if (auto p = InsertPolicyRow(db, *policy, *q_binary, *id); !p.ok()) return p;
    }
    // The policy, if any, holds the id from here on.
    return ReleaseJobResources(db, *id);
  });
}

// One server holds the file (the flock), so its leases never expire: a
// renewal or a release only checks that the run still owns the job.
absl::StatusOr<bool> SqliteStore::RenewLease(int64_t id, const JobLease& lease) {
  bool cancel_requested = false;
  absl::Status s = Read([&](Connection& db) -> absl::Status {
    auto row = ReadJobRow(db, id);
    if (!row.ok()) return row.status();
    if (auto l = CheckLease(*row, lease, JobName(id)); !l.ok()) return l;
    if (auto g = Guard(JobTransition::kRenewLease, *row, pb::JOB_STATE_RUNNING, JobName(id));
        !g.ok()) {
      return absl::AbortedError(g.message());
    }
    cancel_requested = row->cancel_requested;
    return absl::OkStatus();
  });
  if (!s.ok()) return s;
  return cancel_requested;
}

absl::Status SqliteStore::ReleaseLease(int64_t id, const JobLease& lease) {
  return RenewLease(id, lease).status();
}

absl::StatusOr<std::vector<JobChange>> SqliteStore::AwaitJobChanges(absl::Duration, bool*) {
  return absl::UnimplementedError("a SQLite database has one server: no other announces changes");
}

absl::StatusOr<std::vector<int64_t>> SqliteStore::InterruptRunningJobs() {
  std::vector<int64_t> requeued;
  absl::Status s = Write([&](Connection& db) -> absl::Status {
    auto running = IdsInState(db, pb::JOB_STATE_RUNNING);
    if (!running.ok()) return running.status();
    for (const int64_t id : *running) {
      auto row = ReadJobRow(db, id);
      if (!row.ok()) return row.status();
      pb::Job job;
      if (!ParseJobData(id, row->data, &job)) {
        if (auto m = MarkDamaged(db, id, *row); !m.ok()) return m;
        continue;
      }
      if (row->cancel_requested) {
        // Cancelled before the stop: end it rather than resume it.
        if (auto g =
                Guard(JobTransition::kCancelInterrupted, *row, pb::JOB_STATE_CANCELLED, job.name());
            !g.ok()) {
          return g;
        }
        job.clear_result();
        auto event = EndEvent(db, job, id, pb::JOB_STATE_CANCELLED, "cancelled by request");
        if (!event.ok()) return event.status();
        if (auto w = WriteJobRow(db, JobTransition::kCancelInterrupted, id, job, nullptr); !w.ok())
          return w;
        if (auto r = ReleaseJobResources(db, id); !r.ok()) return r;
        if (auto e = InsertEvents(db, id, {*event}); !e.ok()) return e;
        continue;
      }
      if (auto g = Guard(JobTransition::kInterrupt, *row, pb::JOB_STATE_QUEUED, job.name());
          !g.ok()) {
        return g;
      }
      job.set_state(pb::JOB_STATE_QUEUED);
      job.set_restarts(job.restarts() + 1);
      if (auto w = WriteJobRow(db, JobTransition::kInterrupt, id, job, nullptr); !w.ok()) return w;
      requeued.push_back(id);
    }
    // Queued rows that do not parse would fail their claim; end them now.
    // (The jobs just re-queued parsed, so none of them is among these.)
    auto queued = IdsInState(db, pb::JOB_STATE_QUEUED);
    if (!queued.ok()) return queued.status();
    for (const int64_t id : *queued) {
      auto row = ReadJobRow(db, id);
      if (!row.ok()) return row.status();
      pb::Job job;
      if (ParseJobData(id, row->data, &job)) continue;
      if (auto m = MarkDamaged(db, id, *row); !m.ok()) return m;
    }
    return absl::OkStatus();
  });
  if (!s.ok()) return s;
  return requeued;
}

absl::StatusOr<pb::Job> SqliteStore::CancelQueuedJob(int64_t id) {
  pb::Job job;
  bool damaged = false;
  absl::Status s = Write([&](Connection& db) -> absl::Status {
    auto row = ReadJobRow(db, id);
    if (!row.ok()) return row.status();
    if (auto g = Guard(JobTransition::kCancelQueued, *row, pb::JOB_STATE_CANCELLED, JobName(id));
        !g.ok()) {
      return g;
    }
    if (!ParseJobData(id, row->data, &job)) {
      damaged = true;
      return MarkDamaged(db, id, *row);
    }
    auto event =
        EndEvent(db, job, id, pb::JOB_STATE_CANCELLED, "cancelled by request while queued");
    if (!event.ok()) return event.status();
    if (auto w = WriteJobRow(db, JobTransition::kCancelQueued, id, job, nullptr); !w.ok()) return w;
    if (auto r = ReleaseJobResources(db, id); !r.ok()) return r;
    return InsertEvents(db, id, {*event});
  });
  if (!s.ok()) return s;
  if (damaged) return absl::DataLossError(absl::StrCat(JobName(id), " does not parse"));
  return job;
}

absl::Status SqliteStore::RequestCancel(int64_t id) {
  return Write([&](Connection& db) -> absl::Status {
    auto row = ReadJobRow(db, id);
    if (!row.ok()) return row.status();
    if (auto g = Guard(JobTransition::kRequestCancel, *row, pb::JOB_STATE_RUNNING, JobName(id));
        !g.ok()) {
      return g;
    }
    auto mark =
        db.Prepare(absl::StrCat("UPDATE jobs SET cancel_requested = 1 WHERE id = ? AND state IN ",
                                FromStatesSql(JobTransition::kRequestCancel)));
    if (!mark.ok()) return mark.status();
    return mark->Bind(1, id).Run();
  });
}

absl::Status SqliteStore::DeleteJob(int64_t id) {
  return Write([&](Connection& db) -> absl::Status {
    auto find = db.Prepare("SELECT state FROM jobs WHERE id = ?");
    if (!find.ok()) return find.status();
    find->Bind(1, id);
    auto row = find->Step();
    if (!row.ok()) return row.status();
    if (!*row) return absl::NotFoundError(absl::StrCat("jobs/", id, " does not exist"));
    const auto state = static_cast<pb::JobState>(find->ColumnInt(0));
    if (!IsTerminal(state)) {
      return absl::FailedPreconditionError(absl::StrCat(
          "jobs/", id, " is ", pb::JobState_Name(state), "; cancel it before deleting it"));
    }
    auto del = db.Prepare("DELETE FROM jobs WHERE id = ?");
    if (!del.ok()) return del.status();
    return del->Bind(1, id).Run();
  });
}

absl::StatusOr<std::vector<EventBatch>> SqliteStore::ReadEventBatches(int64_t job_id,
                                                                      int64_t after_sequence,
                                                                      int max_rows) {
  std::vector<EventBatch> batches;
  absl::Status s = Read([&](Connection& db) -> absl::Status {
    auto stmt = db.Prepare(
        "SELECT first_seq, last_seq, format, data FROM job_event_batches "
        "WHERE job_id = ? AND last_seq > ? ORDER BY last_seq LIMIT ?");
    if (!stmt.ok()) return stmt.status();
    stmt->Bind(1, job_id).Bind(2, after_sequence).Bind(3, static_cast<int64_t>(max_rows));
    for (;;) {
      auto row = stmt->Step();
      if (!row.ok()) return row.status();
      if (!*row) return absl::OkStatus();
      auto batch = DecodeEventRow(stmt->ColumnInt(0), stmt->ColumnInt(1), stmt->ColumnInt(2),
                                  stmt->ColumnBlob(3));
      if (!batch.ok()) {
        return absl::DataLossError(absl::StrCat(JobName(job_id), ": ", batch.status().message()));
      }
      batches.push_back(*std::move(batch));
    }
  });
  if (!s.ok()) return s;
  return batches;
}

absl::StatusOr<int64_t> SqliteStore::LastSequence(int64_t job_id) {
  int64_t last = 0;
  absl::Status s = Read([&](Connection& db) -> absl::Status {
    auto found = StoredLastSequence(db, job_id);
    if (!found.ok()) return found.status();
    last = *found;
    return absl::OkStatus();
  });
  if (!s.ok()) return s;
  return last;
}

// --- Moving a library ---

namespace {

// NOT_FOUND unless domain `id` exists.
absl::Status DomainExists(Connection& db, const std::string& id) {
  auto stmt = db.Prepare("SELECT 1 FROM domains WHERE id = ?");
  if (!stmt.ok()) return stmt.status();
  auto row = stmt->Bind(1, id).Step();
  if (!row.ok()) return row.status();
  if (!*row) return absl::NotFoundError(absl::StrCat("domains/", id, " does not exist"));
  return absl::OkStatus();
}

}  // namespace

absl::StatusOr<Store::JobRecord> SqliteStore::GetJobRecord(int64_t id) {
  JobRecord record;
  absl::Status s = Read([&](Connection& db) -> absl::Status {
    auto stmt = db.Prepare(
        "SELECT data, domain_id, COALESCE(request_id, ''), COALESCE(request_fingerprint, x''),"
        " COALESCE(damaged_data, x'') FROM jobs WHERE id = ?");
    if (!stmt.ok()) return stmt.status();
    auto row = stmt->Bind(1, id).Step();
    if (!row.ok()) return row.status();
    if (!*row) return absl::NotFoundError(absl::StrCat(JobName(id), " does not exist"));
    if (!ParseJobData(id, stmt->ColumnBlob(0), &record.job)) {
      return absl::DataLossError(absl::StrCat(JobName(id), ": the stored job does not parse"));
    }
    record.domain_id = stmt->ColumnText(1);
    record.request_id = stmt->ColumnText(2);
    record.request_fingerprint = stmt->ColumnBlob(3);
    record.damaged_data = stmt->ColumnBlob(4);
    return absl::OkStatus();
  });
  if (!s.ok()) return s;
  return record;
}

absl::Status SqliteStore::CopyInJob(const JobRecord& record,
                                    const std::vector<EventBatch>& events) {
  auto id = CheckCopiedJob(record.job, events);
  if (!id.ok()) return id.status();
  return Write([&](Connection& db) -> absl::Status {
    if (auto d = DomainExists(db, record.domain_id); !d.ok()) return d;
    auto taken = db.Prepare("SELECT 1 FROM jobs WHERE id = ?");
    if (!taken.ok()) return taken.status();
    auto row = taken->Bind(1, *id).Step();
    if (!row.ok()) return row.status();
    if (*row) return absl::AlreadyExistsError(absl::StrCat(record.job.name(), " already exists"));
    // AUTOINCREMENT's counter: the highest id this database ever gave.
    auto counter =
        db.Prepare("SELECT COALESCE(MAX(seq), 0) FROM sqlite_sequence WHERE name = 'jobs'");
    if (!counter.ok()) return counter.status();
    if (auto r = counter->Step(); !r.ok()) return r.status();
    if (*id <= counter->ColumnInt(0)) {
      return absl::FailedPreconditionError(
          absl::StrCat(record.job.name(),
                       " was a job of this database that was deleted; ids "
                       "are never given twice"));
    }
    if (!record.request_id.empty()) {
      auto earlier = JobOfRequest(db, record.request_id);
      if (earlier.ok()) {
        return absl::AlreadyExistsError(absl::StrCat("the request_id of ", record.job.name(),
                                                     " is taken by ", earlier->first.name()));
      }
      if (!absl::IsNotFound(earlier.status())) return earlier.status();
    }
    auto insert = db.Prepare(
        "INSERT INTO jobs(id, state, domain_id, request_id, request_fingerprint, data,"
        " damaged_data) VALUES(?, ?, ?, ?, ?, ?, ?)");
    if (!insert.ok()) return insert.status();
    insert->Bind(1, *id)
        .Bind(2, static_cast<int64_t>(record.job.state()))
        .Bind(3, record.domain_id)
        .BindBlob(6, record.job.SerializeAsString());
    // Empty is NULL, as PostgreSQL's copy stores it (a job submitted
    // there without a request_id still has a fingerprint).
    if (record.request_id.empty()) {
      insert->BindNull(4);
    } else {
      insert->Bind(4, record.request_id);
    }
    if (record.request_fingerprint.empty()) {
      insert->BindNull(5);
    } else {
      insert->BindBlob(5, record.request_fingerprint);
    }
    if (record.damaged_data.empty()) {
      insert->BindNull(7);
    } else {
      insert->BindBlob(7, record.damaged_data);
    }
    if (auto r = insert->Run(); !r.ok()) return r;
    for (const EventBatch& batch : events) {
      if (auto e = InsertEvents(db, *id, batch); !e.ok()) return e;
    }
    return absl::OkStatus();
  });
}

absl::Status SqliteStore::CopyInPolicy(const pb::Policy& policy, const std::string& q_binary) {
  if (auto c = CheckCopiedPolicy(policy, q_binary); !c.ok()) return c;
  return Write([&](Connection& db) -> absl::Status {
    if (auto d = DomainExists(db, policy.domain().substr(std::string("domains/").size()));
        !d.ok()) {
      return d;
    }
    return InsertPolicyRow(db, policy, q_binary);
  });
}

}  // namespace policy_reuse::server
