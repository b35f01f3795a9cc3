#include "server/store.h"

#include <algorithm>
#include <type_traits>
#include <utility>

#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "common/office.h"
#include "common/policy_codec.h"
#include "nlohmann/json.hpp"
#include "server/events.h"

namespace policy_reuse::server {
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
};
static_assert(std::size(kMigrations) == kSchemaVersion);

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
template <typename Message>
absl::Status ReadPage(Statement& stmt, int page_size, absl::string_view what, Page<Message>& page) {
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
    auto parsed = ParseBlob<Message>(stmt.ColumnBlob(1), what);
    if (!parsed.ok()) return parsed.status();
    page.items.push_back(*std::move(parsed));
  }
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

std::string LabelsJson(const google::protobuf::Map<std::string, std::string>& labels) {
  nlohmann::json j = nlohmann::json::object();
  for (const auto& [k, v] : labels) j[k] = v;
  return j.dump();
}

absl::Status InsertPolicyRow(Connection& db, const pb::Policy& policy,
                             const std::string& q_binary) {
  auto stmt = db.Prepare(
      "INSERT INTO policies(id, domain_id, goals_key, labels, meta, q_table, checksum)"
      " VALUES(?, ?, ?, ?, ?, ?, ?)");
  if (!stmt.ok()) return stmt.status();
  absl::Status s = stmt->Bind(1, policy.name().substr(std::string("policies/").size()))
                       .Bind(2, policy.domain().substr(std::string("domains/").size()))
                       .Bind(3, GoalsKey(policy.task()))
                       .Bind(4, LabelsJson(policy.labels()))
                       .BindBlob(5, policy.SerializeAsString())
                       .BindBlob(6, q_binary)
                       .Bind(7, static_cast<int64_t>(policy.checksum()))
                       .Run();
  if (absl::IsAlreadyExists(s)) {
    return absl::AlreadyExistsError(absl::StrCat(policy.name(), " already exists"));
  }
  return s;
}

}  // namespace

std::string GoalsKey(const pb::Task& task) {
  std::vector<std::pair<int, int>> goals;
  for (const pb::Cell& c : task.goals()) goals.emplace_back(c.x(), c.y());
  std::sort(goals.begin(), goals.end());
  return absl::StrJoin(goals, ";", [](std::string* out, const std::pair<int, int>& g) {
    absl::StrAppend(out, g.first, ",", g.second);
  });
}

absl::StatusOr<std::unique_ptr<Store>> Store::Open(const std::string& path,
                                                   const StoreOptions& options) {
  auto writer = Connection::Open(path, options.sqlite);
  if (!writer.ok()) return writer.status();
  auto store = std::unique_ptr<Store>(new Store(path, options, *std::move(writer)));
  {
    absl::MutexLock lock(&store->write_mu_);
    if (auto s = store->Migrate(); !s.ok()) return s;
  }
  if (auto s = store->EnsureOfficeDomain(); !s.ok()) return s;
  return store;
}

absl::Status Store::Migrate() {
  auto version_stmt = writer_->Prepare("PRAGMA user_version");
  if (!version_stmt.ok()) return version_stmt.status();
  auto row = version_stmt->Step();
  if (!row.ok()) return row.status();
  const int version = static_cast<int>(version_stmt->ColumnInt(0));
  if (version > kSchemaVersion) {
    return absl::FailedPreconditionError(absl::StrCat("database ", path_, " has schema version ",
                                                      version, "; this prserver knows up to ",
                                                      kSchemaVersion, ". Upgrade prserver."));
  }
  for (int v = version; v < kSchemaVersion; ++v) {
    if (auto s = writer_->Exec("BEGIN IMMEDIATE"); !s.ok()) return s;
    absl::Status s = writer_->Exec(kMigrations[v]);
    if (s.ok()) s = writer_->Exec(absl::StrCat("PRAGMA user_version = ", v + 1));
    if (!s.ok()) {
      (void)writer_->Exec("ROLLBACK");
      return absl::Status(s.code(), absl::StrCat("migrating to schema ", v + 1, ": ", s.message()));
    }
    if (auto c = writer_->Exec("COMMIT"); !c.ok()) return c;
  }
  return absl::OkStatus();
}

absl::Status Store::EnsureOfficeDomain() {
  pb::Domain office;
  office.set_name("domains/office");
  office.set_map_text(std::string(OfficeMapText()));
  office.set_width(OfficeMap().width());
  office.set_height(OfficeMap().height());
  office.set_num_states(OfficeMap().num_cells());
  office.set_builtin(true);
  *office.mutable_create_time() = Now();
  return Write([&](Connection& db) -> absl::Status {
    auto stmt =
        db.Prepare("INSERT OR IGNORE INTO domains(id, builtin, data) VALUES('office', 1, ?)");
    if (!stmt.ok()) return stmt.status();
    return stmt->BindBlob(1, office.SerializeAsString()).Run();
  });
}

absl::Status Store::Write(const std::function<absl::Status(Connection&)>& body) {
  absl::MutexLock lock(&write_mu_);
  if (auto s = writer_->Exec("BEGIN IMMEDIATE"); !s.ok()) return s;
  absl::Status s = body(*writer_);
  if (s.ok()) s = writer_->Exec("COMMIT");
  if (!s.ok()) (void)writer_->Exec("ROLLBACK");
  return s;
}

absl::Status Store::Read(const std::function<absl::Status(Connection&)>& body) {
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

absl::Status Store::CreateDomain(const pb::Domain& domain) {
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

absl::StatusOr<pb::Domain> Store::GetDomain(const std::string& id) {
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

absl::StatusOr<Page<pb::Domain>> Store::ListDomains(int page_size, const std::string& after) {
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

absl::Status Store::DeleteDomain(const std::string& id) {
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

absl::Status Store::InsertPolicy(const pb::Policy& policy, const std::string& q_binary) {
  return Write([&](Connection& db) { return InsertPolicyRow(db, policy, q_binary); });
}

absl::StatusOr<pb::Policy> Store::GetPolicy(const std::string& id) {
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

absl::StatusOr<std::string> Store::GetPolicyTable(const std::string& id) {
  std::string bytes;
  absl::Status s = Read([&](Connection& db) -> absl::Status {
    auto stmt = db.Prepare("SELECT q_table, checksum FROM policies WHERE id = ?");
    if (!stmt.ok()) return stmt.status();
    stmt->Bind(1, id);
    auto row = stmt->Step();
    if (!row.ok()) return row.status();
    if (!*row) return absl::NotFoundError(absl::StrCat("policies/", id, " does not exist"));
    bytes = stmt->ColumnBlob(0);
    if (Crc32(bytes) != static_cast<uint32_t>(stmt->ColumnInt(1))) {
      return absl::DataLossError(
          absl::StrCat("stored Q table of policies/", id, " fails its checksum"));
    }
    return absl::OkStatus();
  });
  if (!s.ok()) return s;
  return bytes;
}

absl::StatusOr<Page<pb::Policy>> Store::ListPolicies(const PolicyFilter& filter, int page_size,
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

absl::Status Store::DeletePolicy(const std::string& id) {
  return Write([&](Connection& db) -> absl::Status {
    auto stmt = db.Prepare("DELETE FROM policies WHERE id = ?");
    if (!stmt.ok()) return stmt.status();
    if (auto s = stmt->Bind(1, id).Run(); !s.ok()) return s;
    if (db.Changes() == 0)
      return absl::NotFoundError(absl::StrCat("policies/", id, " does not exist"));
    return absl::OkStatus();
  });
}

absl::StatusOr<std::vector<std::string>> Store::PolicyIdsOfDomain(const std::string& domain_id) {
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

absl::Status InsertEvents(Connection& db, int64_t job_id, const std::vector<pb::JobEvent>& events) {
  if (events.empty()) return absl::OkStatus();
  auto stmt = db.Prepare("INSERT INTO job_events(job_id, seq, data) VALUES(?, ?, ?)");
  if (!stmt.ok()) return stmt.status();
  for (const pb::JobEvent& e : events) {
    stmt->Reset();
    absl::Status s =
        stmt->Bind(1, job_id).Bind(2, e.sequence()).BindBlob(3, e.SerializeAsString()).Run();
    if (!s.ok()) return s;
  }
  return absl::OkStatus();
}

absl::StatusOr<int64_t> JobIdFromName(const std::string& name) {
  int64_t id = 0;
  if (!absl::SimpleAtoi(absl::string_view(name).substr(5), &id)) {
    return absl::InternalError(absl::StrCat("bad job name ", name));
  }
  return id;
}

}  // namespace

absl::StatusOr<int64_t> Store::InsertJob(pb::Job job, const pb::JobEvent& first_event,
                                         const std::string& request_id, bool* existed) {
  *existed = false;
  int64_t id = 0;
  absl::Status s = Write([&](Connection& db) -> absl::Status {
    if (!request_id.empty()) {
      auto find = db.Prepare("SELECT id FROM jobs WHERE request_id = ?");
      if (!find.ok()) return find.status();
      find->Bind(1, request_id);
      auto row = find->Step();
      if (!row.ok()) return row.status();
      if (*row) {
        id = find->ColumnInt(0);
        *existed = true;
        return absl::OkStatus();
      }
    }
    auto stmt =
        db.Prepare("INSERT INTO jobs(state, domain_id, request_id, data) VALUES(?, ?, ?, x'')");
    if (!stmt.ok()) return stmt.status();
    stmt->Bind(1, static_cast<int64_t>(job.state()))
        .Bind(2, job.spec().domain().substr(std::string("domains/").size()));
    if (request_id.empty()) {
      stmt->BindNull(3);
    } else {
      stmt->Bind(3, request_id);
    }
    if (auto r = stmt->Run(); !r.ok()) return r;
    id = db.LastInsertRowId();
    job.set_name(absl::StrCat("jobs/", id));
    job.set_last_sequence(first_event.sequence());
    auto update = db.Prepare("UPDATE jobs SET data = ? WHERE id = ?");
    if (!update.ok()) return update.status();
    if (auto r = update->BindBlob(1, job.SerializeAsString()).Bind(2, id).Run(); !r.ok()) return r;
    pb::JobEvent event = first_event;
    event.set_job(job.name());
    return InsertEvents(db, id, {event});
  });
  if (!s.ok()) return s;
  return id;
}

absl::StatusOr<pb::Job> Store::GetJob(int64_t id) {
  pb::Job job;
  absl::Status s = Read([&](Connection& db) -> absl::Status {
    auto stmt = db.Prepare("SELECT data FROM jobs WHERE id = ?");
    if (!stmt.ok()) return stmt.status();
    stmt->Bind(1, id);
    auto one = ReadOne<pb::Job>(*stmt, absl::StrCat("jobs/", id), "job");
    if (!one.ok()) return one.status();
    job = *std::move(one);
    return absl::OkStatus();
  });
  if (!s.ok()) return s;
  return job;
}

absl::StatusOr<Page<pb::Job>> Store::ListJobs(pb::JobState state, int page_size,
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
    return ReadPage(*stmt, page_size, "job", page);
  });
  if (!s.ok()) return s;
  return page;
}

absl::StatusOr<std::vector<int64_t>> Store::JobIdsInState(pb::JobState state) {
  std::vector<int64_t> ids;
  absl::Status s = Read([&](Connection& db) -> absl::Status {
    auto stmt = db.Prepare("SELECT id FROM jobs WHERE state = ? ORDER BY id");
    if (!stmt.ok()) return stmt.status();
    stmt->Bind(1, static_cast<int64_t>(state));
    return ReadColumn(*stmt, ids);
  });
  if (!s.ok()) return s;
  return ids;
}

absl::Status Store::UpdateJob(const pb::Job& job, const std::vector<pb::JobEvent>& events,
                              const pb::Policy* policy, const std::string* q_binary) {
  auto id = JobIdFromName(job.name());
  if (!id.ok()) return id.status();
  absl::Status s = Write([&](Connection& db) -> absl::Status {
    auto stmt = db.Prepare("UPDATE jobs SET state = ?, data = ? WHERE id = ?");
    if (!stmt.ok()) return stmt.status();
    absl::Status r = stmt->Bind(1, static_cast<int64_t>(job.state()))
                         .BindBlob(2, job.SerializeAsString())
                         .Bind(3, *id)
                         .Run();
    if (!r.ok()) return r;
    if (auto e = InsertEvents(db, *id, events); !e.ok()) return e;
    if (policy == nullptr) return absl::OkStatus();
    return InsertPolicyRow(db, *policy, *q_binary);
  });
  return s;
}

absl::Status Store::DeleteJob(int64_t id) {
  return Write([&](Connection& db) -> absl::Status {
    auto find = db.Prepare("SELECT state FROM jobs WHERE id = ?");
    if (!find.ok()) return find.status();
    find->Bind(1, id);
    auto row = find->Step();
    if (!row.ok()) return row.status();
    if (!*row) return absl::NotFoundError(absl::StrCat("jobs/", id, " does not exist"));
    const auto state = static_cast<pb::JobState>(find->ColumnInt(0));
    if (state == pb::QUEUED || state == pb::RUNNING) {
      return absl::FailedPreconditionError(absl::StrCat(
          "jobs/", id, " is ", pb::JobState_Name(state), "; cancel it before deleting it"));
    }
    auto del = db.Prepare("DELETE FROM jobs WHERE id = ?");
    if (!del.ok()) return del.status();
    return del->Bind(1, id).Run();
  });
}

absl::StatusOr<std::vector<pb::JobEvent>> Store::ReadEvents(int64_t job_id, int64_t after_sequence,
                                                            int limit) {
  std::vector<pb::JobEvent> events;
  absl::Status s = Read([&](Connection& db) -> absl::Status {
    auto stmt =
        db.Prepare("SELECT data FROM job_events WHERE job_id = ? AND seq > ? ORDER BY seq LIMIT ?");
    if (!stmt.ok()) return stmt.status();
    stmt->Bind(1, job_id).Bind(2, after_sequence).Bind(3, static_cast<int64_t>(limit));
    for (;;) {
      auto row = stmt->Step();
      if (!row.ok()) return row.status();
      if (!*row) return absl::OkStatus();
      auto parsed = ParseBlob<pb::JobEvent>(stmt->ColumnBlob(0), "job event");
      if (!parsed.ok()) return parsed.status();
      events.push_back(*std::move(parsed));
    }
  });
  if (!s.ok()) return s;
  return events;
}

absl::StatusOr<int64_t> Store::LastSequence(int64_t job_id) {
  int64_t last = 0;
  absl::Status s = Read([&](Connection& db) -> absl::Status {
    auto stmt = db.Prepare("SELECT COALESCE(MAX(seq), 0) FROM job_events WHERE job_id = ?");
    if (!stmt.ok()) return stmt.status();
    stmt->Bind(1, job_id);
    if (auto r = stmt->Step(); !r.ok()) return r.status();
    last = stmt->ColumnInt(0);
    return absl::OkStatus();
  });
  if (!s.ok()) return s;
  return last;
}

}  // namespace policy_reuse::server
