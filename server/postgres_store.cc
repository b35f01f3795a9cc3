#include "server/postgres_store.h"

#include <libpq-fe.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <map>
#include <optional>
#include <pqxx/pqxx>
#include <thread>
#include <utility>
#include <vector>

#include "absl/base/thread_annotations.h"
#include "absl/random/random.h"
#include "absl/strings/match.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "absl/strings/str_split.h"
#include "absl/strings/strip.h"
#include "absl/synchronization/mutex.h"
#include "absl/time/clock.h"
#include "common/policy_codec.h"
#include "server/events.h"
#include "server/log.h"
#include "server/names.h"
#include "server/store_rows.h"

namespace policy_reuse::server {

using namespace store_rows;  // NOLINT(google-build-using-namespace)

namespace {

using Tx = pqxx::transaction_base;

// Each entry migrates from version i to i + 1; never edit one that shipped.
constexpr const char* kMigrations[] = {
    // 1: the layout of SQLite's schema 3 (sqlite_store.cc), in PostgreSQL's
    // types. Job ids come from a counter row rather than a sequence, so a
    // submission that rolls back uses no id, as in SQLite.
    R"sql(
CREATE TABLE schema_version(version INTEGER NOT NULL);
INSERT INTO schema_version VALUES(0);
CREATE TABLE counters(name TEXT PRIMARY KEY, value BIGINT NOT NULL);
INSERT INTO counters VALUES('jobs', 0);
CREATE TABLE domains(
  id TEXT COLLATE "C" PRIMARY KEY,
  builtin BOOLEAN NOT NULL,
  data BYTEA NOT NULL);
CREATE TABLE policies(
  id TEXT COLLATE "C" PRIMARY KEY,
  domain_id TEXT COLLATE "C" NOT NULL REFERENCES domains(id),
  goals_key TEXT COLLATE "C" NOT NULL,
  labels JSONB NOT NULL,
  meta BYTEA NOT NULL,
  q_table BYTEA NOT NULL,
  checksum BIGINT NOT NULL);
CREATE INDEX policies_by_domain ON policies(domain_id, id);
CREATE TABLE jobs(
  id BIGINT PRIMARY KEY,
  state INTEGER NOT NULL,
  domain_id TEXT COLLATE "C" NOT NULL REFERENCES domains(id),
  request_id TEXT COLLATE "C" UNIQUE,
  request_fingerprint BYTEA,
  owner TEXT COLLATE "C",
  generation BIGINT NOT NULL DEFAULT 0,
  cancel_requested BOOLEAN NOT NULL DEFAULT FALSE,
  policy_id TEXT COLLATE "C" UNIQUE,
  data BYTEA NOT NULL,
  damaged_data BYTEA);
CREATE INDEX jobs_by_state ON jobs(state, id);
CREATE TABLE job_candidates(
  job_id BIGINT NOT NULL REFERENCES jobs(id) ON DELETE CASCADE,
  policy_id TEXT COLLATE "C" NOT NULL,
  PRIMARY KEY(job_id, policy_id));
CREATE INDEX job_candidates_by_policy ON job_candidates(policy_id);
CREATE TABLE job_checkpoints(
  job_id BIGINT PRIMARY KEY REFERENCES jobs(id) ON DELETE CASCADE,
  sequence BIGINT NOT NULL,
  data BYTEA NOT NULL);
CREATE TABLE job_event_batches(
  job_id BIGINT NOT NULL REFERENCES jobs(id) ON DELETE CASCADE,
  last_seq BIGINT NOT NULL,
  first_seq BIGINT NOT NULL,
  format INTEGER NOT NULL,
  data BYTEA NOT NULL,
  PRIMARY KEY(job_id, last_seq));
-- Q tables, checkpoints and event batches compress little: stored as they
-- are, out of line, without spending CPU on trying.
ALTER TABLE policies ALTER COLUMN q_table SET STORAGE EXTERNAL;
ALTER TABLE job_checkpoints ALTER COLUMN data SET STORAGE EXTERNAL;
ALTER TABLE job_event_batches ALTER COLUMN data SET STORAGE EXTERNAL;
)sql",
    // 2: leases that expire, for replicas sharing the database. A RUNNING
    // row without an expiry (claimed by a one-server prserver of schema 1)
    // counts as expired: its server has stopped (Migrate refuses to run
    // while one holds kSchema1ServerLock), so it resumes at the first claim
    // rather than a lease later.
    R"sql(
ALTER TABLE jobs ADD COLUMN lease_expires TIMESTAMPTZ;
)sql",
};
static_assert(std::size(kMigrations) == kPostgresSchemaVersion);

// The advisory lock a prserver of schema 1 (one server per database, no
// leases) held for as long as it ran; pg_locks shows it as classid 'prsv',
// objid 1. The upgrade to schema 2 takes it for its transaction: refused
// while an old server runs, whose jobs it would otherwise hand to replicas
// while that server still runs them, and it keeps one from starting
// meanwhile.
constexpr int64_t kSchema1ServerLockClass = 0x70727376;
constexpr int64_t kSchema1ServerLock = (kSchema1ServerLockClass << 32) | 1;

// The channel every job change is announced on (NOTIFY is per database, so
// replicas of other databases on the same cluster hear nothing of it). The
// payload: "id state cancel_requested last_sequence owner".
constexpr char kChangeChannel[] = "prserver_job_changes";

pqxx::binarystring Bytes(const std::string& bytes) {
  return pqxx::binarystring(bytes.data(), bytes.size());
}
std::string BytesOf(const pqxx::field& field) { return pqxx::binarystring(field).str(); }

std::string Trimmed(const char* message) {
  return std::string(absl::StripTrailingAsciiWhitespace(message));
}

// The status for an error the database reported (SQLSTATE classes).
absl::Status FromSqlError(const pqxx::sql_error& e) {
  const std::string& state = e.sqlstate();
  const std::string message = absl::StrCat("PostgreSQL: ", Trimmed(e.what()));
  if (state == "23505") return absl::AlreadyExistsError(message);
  if (absl::StartsWith(state, "23")) return absl::FailedPreconditionError(message);
  if (state == "53100") return absl::ResourceExhaustedError(message);
  if (absl::StartsWith(state, "08") || absl::StartsWith(state, "57P") || state == "53300") {
    return absl::UnavailableError(message);
  }
  return absl::InternalError(message);
}

struct ParsedUri {
  std::string conninfo;  // key='value' pairs for libpq.
  std::string display;   // postgresql://user@host:port/dbname
};

// libpq's conninfo quoting: single quotes, with ' and \ escaped.
std::string Quote(const std::string& value) {
  std::string out = "'";
  for (const char c : value) {
    if (c == '\'' || c == '\\') out += '\\';
    out += c;
  }
  return out + "'";
}

absl::StatusOr<ParsedUri> ParseUri(const std::string& uri, const PostgresOptions& options) {
  char* error = nullptr;
  PQconninfoOption* parsed = PQconninfoParse(uri.c_str(), &error);
  if (parsed == nullptr) {
    const std::string why = error != nullptr ? Trimmed(error) : "out of memory";
    if (error != nullptr) PQfreemem(error);
    return absl::InvalidArgumentError(absl::StrCat("--db is not a valid PostgreSQL URI: ", why));
  }
  std::map<std::string, std::string> set;
  for (const PQconninfoOption* o = parsed; o->keyword != nullptr; ++o) {
    if (o->val != nullptr && *o->val != '\0') set[o->keyword] = o->val;
  }
  PQconninfoFree(parsed);
  if (set.count("password") != 0) {
    return absl::InvalidArgumentError(
        "--db holds a password, which every local user can read on the command line; give "
        "it in a PGPASSFILE (a .pgpass file of mode 0600) or in PGPASSWORD instead");
  }
  ParsedUri out;
  out.display = "postgresql://";
  if (set.count("user") != 0) absl::StrAppend(&out.display, set["user"], "@");
  absl::StrAppend(&out.display, set.count("host") != 0 ? set["host"] : set["hostaddr"]);
  if (set.count("port") != 0) absl::StrAppend(&out.display, ":", set["port"]);
  absl::StrAppend(&out.display, "/", set["dbname"]);
  // Defaults for what the URI does not say.
  set.try_emplace("connect_timeout",
                  std::to_string(std::max<int64_t>(
                      1, absl::ToInt64Seconds(options.connect_timeout + absl::Milliseconds(999)))));
  char host[256] = {};
  if (gethostname(host, sizeof(host) - 1) != 0) host[0] = '\0';
  set.try_emplace("application_name", absl::StrCat("prserver ", host, ":", getpid()));
  set.try_emplace("keepalives", "1");
  set.try_emplace("keepalives_idle", "30");
  set.try_emplace("keepalives_interval", "10");
  set.try_emplace("keepalives_count", "3");
  std::vector<std::string> pairs;
  pairs.reserve(set.size());
  for (const auto& [key, value] : set) pairs.push_back(absl::StrCat(key, "=", Quote(value)));
  out.conninfo = absl::StrJoin(pairs, " ");
  return out;
}

// --- Rows ---

template <typename Message>
absl::StatusOr<Message> ParseBytes(const std::string& bytes, absl::string_view what) {
  Message m;
  if (!m.ParseFromString(bytes)) {
    return absl::DataLossError(absl::StrCat("stored ", what, " does not parse"));
  }
  return m;
}

// A page from the rows of a `SELECT key, bytes ... LIMIT page_size + 1`:
// the extra row only tells that another page follows.
template <typename Message, typename Parse>
absl::StatusOr<Page<Message>> PageOf(const pqxx::result& rows, int page_size, const Parse& parse) {
  Page<Message> page;
  std::string last;
  for (const auto& row : rows) {
    if (static_cast<int>(page.items.size()) == page_size) {
      page.next_key = last;
      break;
    }
    last = row[0].as<std::string>();
    absl::StatusOr<Message> item = parse(last, BytesOf(row[1]));
    if (!item.ok()) return item.status();
    page.items.push_back(*std::move(item));
  }
  return page;
}

absl::StatusOr<JobRow> ReadJobRow(Tx& tx, int64_t id) {
  const pqxx::result r = tx.exec_params(
      "SELECT state, COALESCE(owner, ''), generation, cancel_requested, data FROM jobs"
      " WHERE id = $1 FOR UPDATE",
      id);
  if (r.empty()) return absl::NotFoundError(absl::StrCat(JobName(id), " does not exist"));
  return JobRow{static_cast<pb::JobState>(r[0][0].as<int>()), r[0][1].as<std::string>(),
                r[0][2].as<int64_t>(), r[0][3].as<bool>(), BytesOf(r[0][4])};
}

// Writes the job row for `transition`, conditional on the state (and the
// lease), as sqlite_store.cc's WriteJobRow.
absl::Status WriteJobRow(Tx& tx, JobTransition transition, int64_t id, const pb::Job& job,
                         const JobLease* lease) {
  std::string sql =
      absl::StrCat("UPDATE jobs SET state = $1, data = $2 WHERE id = $3 AND state IN ",
                   FromStatesSql(transition));
  pqxx::result r;
  const int state = static_cast<int>(job.state());
  if (lease != nullptr) {
    sql += " AND owner = $4 AND generation = $5";
    r = tx.exec_params(sql, state, Bytes(job.SerializeAsString()), id, lease->owner,
                       lease->generation);
  } else {
    r = tx.exec_params(sql, state, Bytes(job.SerializeAsString()), id);
  }
  if (r.affected_rows() != 1) {
    return absl::AbortedError(absl::StrCat(job.name(), " changed under this ",
                                           RuleOf(transition).name, "; nothing was written"));
  }
  return absl::OkStatus();
}

void InsertEvents(Tx& tx, int64_t job_id, const EventBatch& events) {
  if (events.empty()) return;
  tx.exec_params(
      "INSERT INTO job_event_batches(job_id, last_seq, first_seq, format, data)"
      " VALUES($1, $2, $3, $4, $5)",
      job_id, events.last_sequence(), events.first_sequence(), static_cast<int>(kBatch),
      Bytes(events.Encode()));
}

absl::Status InsertEvents(Tx& tx, int64_t job_id, const std::vector<pb::JobEvent>& events) {
  auto batch = EventBatch::Of(events);
  if (!batch.ok()) return absl::InternalError(batch.status().message());
  InsertEvents(tx, job_id, *batch);
  return absl::OkStatus();
}

int64_t StoredLastSequence(Tx& tx, int64_t id) {
  return tx
      .exec_params1("SELECT COALESCE(MAX(last_seq), 0) FROM job_event_batches WHERE job_id = $1",
                    id)[0]
      .as<int64_t>();
}

// Announces job `id` as this transaction leaves it, to every replica
// (delivered at COMMIT, in commit order, and not at all on a rollback).
void NotifyChange(Tx& tx, int64_t id) {
  tx.exec_params(
      "SELECT pg_notify($1, id || ' ' || state || ' ' || cancel_requested::int || ' ' ||"
      " COALESCE((SELECT MAX(last_seq) FROM job_event_batches WHERE job_id = $2), 0) || ' ' ||"
      " COALESCE(owner, '')) FROM jobs WHERE id = $2",
      kChangeChannel, id);
}

std::optional<JobChange> ParseChange(const std::string& payload) {
  const std::vector<std::string> parts = absl::StrSplit(payload, absl::MaxSplits(' ', 4));
  JobChange change;
  int state = 0;
  int cancel = 0;
  if (parts.size() != 5 || !absl::SimpleAtoi(parts[0], &change.job_id) ||
      !absl::SimpleAtoi(parts[1], &state) || !absl::SimpleAtoi(parts[2], &cancel) ||
      !absl::SimpleAtoi(parts[3], &change.last_sequence) || !pb::JobState_IsValid(state)) {
    return std::nullopt;
  }
  change.state = static_cast<pb::JobState>(state);
  change.cancel_requested = cancel != 0;
  change.owner = parts[4];
  return change;
}

std::vector<int64_t> IdsInState(Tx& tx, pb::JobState state, bool lock) {
  std::vector<int64_t> ids;
  const pqxx::result r = tx.exec_params(
      absl::StrCat("SELECT id FROM jobs WHERE state = $1 ORDER BY id", lock ? " FOR UPDATE" : ""),
      static_cast<int>(state));
  ids.reserve(r.size());
  for (const auto& row : r) ids.push_back(row[0].as<int64_t>());
  return ids;
}

// The job that reserved policy id `id`, other than `except_job`, or 0.
int64_t JobReservingPolicy(Tx& tx, const std::string& id, int64_t except_job) {
  const pqxx::result r =
      tx.exec_params("SELECT id FROM jobs WHERE policy_id = $1 AND id != $2", id, except_job);
  return r.empty() ? 0 : r[0][0].as<int64_t>();
}

bool PolicyExists(Tx& tx, const std::string& id) {
  return !tx.exec_params("SELECT 1 FROM policies WHERE id = $1", id).empty();
}

// "job-{n}", or "job-{n}-{k}" with the smallest k free.
std::string FreeDefaultPolicyId(Tx& tx, int64_t job_id) {
  std::string id = DefaultPolicyId(job_id);
  for (int k = 1; PolicyExists(tx, id); ++k) id = absl::StrCat(DefaultPolicyId(job_id), "-", k);
  return id;
}

absl::Status InsertPolicyRow(Tx& tx, const pb::Policy& policy, const std::string& q_binary,
                             int64_t owner_job = 0) {
  const std::string id = policy.name().substr(std::string("policies/").size());
  if (const int64_t reserved = JobReservingPolicy(tx, id, owner_job); reserved != 0) {
    return absl::AlreadyExistsError(
        absl::StrCat(policy.name(), " is reserved for the policy jobs/", reserved, " will learn"));
  }
  pb::Policy meta = policy;
  meta.set_checksum(QTableChecksum(q_binary));
  const pqxx::result r = tx.exec_params(
      "INSERT INTO policies(id, domain_id, goals_key, labels, meta, q_table, checksum)"
      " VALUES($1, $2, $3, $4::jsonb, $5, $6, $7) ON CONFLICT (id) DO NOTHING",
      id, policy.domain().substr(std::string("domains/").size()), GoalsKey(policy.task()),
      LabelsJson(policy.labels()), Bytes(meta.SerializeAsString()), Bytes(q_binary),
      static_cast<int64_t>(meta.checksum()));
  if (r.affected_rows() == 0) {
    return absl::AlreadyExistsError(absl::StrCat(policy.name(), " already exists"));
  }
  return absl::OkStatus();
}

void ReleaseJobResources(Tx& tx, int64_t id) {
  tx.exec_params("DELETE FROM job_checkpoints WHERE job_id = $1", id);
  tx.exec_params("DELETE FROM job_candidates WHERE job_id = $1", id);
  tx.exec_params("UPDATE jobs SET policy_id = NULL WHERE id = $1", id);
}

pb::JobEvent EndEvent(Tx& tx, pb::Job& job, int64_t id, pb::JobState state,
                      absl::string_view reason) {
  const int64_t last = StoredLastSequence(tx, id);
  job.set_state(state);
  *job.mutable_end_time() = Now();
  pb::JobEvent event = StateEvent(state, reason);
  event.set_job(job.name());
  event.set_sequence(last + 1);
  job.set_last_sequence(event.sequence());
  return event;
}

absl::Status MarkDamaged(Tx& tx, int64_t id, const JobRow& row) {
  if (auto s = Guard(JobTransition::kDataLoss, row, pb::JOB_STATE_FAILED, JobName(id)); !s.ok())
    return s;
  pb::Job job = DamagedJob(id);
  const pb::JobEvent event = EndEvent(tx, job, id, pb::JOB_STATE_FAILED,
                                      absl::StrCat(kDataLossPrefix, job.error().message()));
  tx.exec_params("UPDATE jobs SET damaged_data = data WHERE id = $1", id);
  if (auto s = WriteJobRow(tx, JobTransition::kDataLoss, id, job, nullptr); !s.ok()) return s;
  ReleaseJobResources(tx, id);
  LogError(
      absl::StrCat(job.name(), ": ", kDataLossPrefix, job.error().message(), "; marked FAILED"));
  if (auto e = InsertEvents(tx, id, {event}); !e.ok()) return e;
  NotifyChange(tx, id);
  return absl::OkStatus();
}

// claim: `id` QUEUED -> RUNNING for `owner`, under a lease that expires
// `lease_seconds` from now. A row that does not parse is marked FAILED
// instead (`*damaged`).
absl::Status ClaimInTransaction(Tx& tx, int64_t id, const std::string& owner, double lease_seconds,
                                Store::ClaimedJob* claimed, bool* damaged) {
  auto row = ReadJobRow(tx, id);
  if (!row.ok()) return row.status();
  if (auto g = Guard(JobTransition::kClaim, *row, pb::JOB_STATE_RUNNING, JobName(id)); !g.ok())
    return g;
  pb::Job job;
  if (!ParseJobData(id, row->data, &job)) {
    *damaged = true;
    return MarkDamaged(tx, id, *row);
  }
  claimed->lease = {owner, row->generation + 1};
  tx.exec_params(
      "UPDATE jobs SET owner = $1, generation = $2, lease_expires = now() + make_interval(secs => "
      "$3) WHERE id = $4",
      owner, claimed->lease.generation, lease_seconds, id);
  const std::vector<pb::JobEvent> events = StartRun(job);
  if (auto w = WriteJobRow(tx, JobTransition::kClaim, id, job, &claimed->lease); !w.ok()) return w;
  if (auto e = InsertEvents(tx, id, events); !e.ok()) return e;
  const pqxx::result checkpoint =
      tx.exec_params("SELECT data FROM job_checkpoints WHERE job_id = $1", id);
  claimed->checkpoint.reset();
  if (!checkpoint.empty()) claimed->checkpoint = BytesOf(checkpoint[0][0]);
  claimed->last_sequence = StoredLastSequence(tx, id);
  claimed->job = std::move(job);
  NotifyChange(tx, id);
  return absl::OkStatus();
}

// interrupt of a RUNNING job (its server stopped, or its lease expired):
// back to QUEUED (restarts + 1) and `*requeued`, or CANCELLED when its
// cancel was requested, or FAILED when its row does not parse.
absl::Status InterruptInTransaction(Tx& tx, int64_t id, bool* requeued) {
  *requeued = false;
  auto row = ReadJobRow(tx, id);
  if (!row.ok()) return row.status();
  pb::Job job;
  if (!ParseJobData(id, row->data, &job)) return MarkDamaged(tx, id, *row);
  if (row->cancel_requested) {
    if (auto g =
            Guard(JobTransition::kCancelInterrupted, *row, pb::JOB_STATE_CANCELLED, job.name());
        !g.ok()) {
      return g;
    }
    job.clear_result();
    const pb::JobEvent event =
        EndEvent(tx, job, id, pb::JOB_STATE_CANCELLED, "cancelled by request");
    if (auto w = WriteJobRow(tx, JobTransition::kCancelInterrupted, id, job, nullptr); !w.ok())
      return w;
    ReleaseJobResources(tx, id);
    if (auto e = InsertEvents(tx, id, {event}); !e.ok()) return e;
    NotifyChange(tx, id);
    return absl::OkStatus();
  }
  if (auto g = Guard(JobTransition::kInterrupt, *row, pb::JOB_STATE_QUEUED, job.name()); !g.ok()) {
    return g;
  }
  job.set_state(pb::JOB_STATE_QUEUED);
  job.set_restarts(job.restarts() + 1);
  if (auto w = WriteJobRow(tx, JobTransition::kInterrupt, id, job, nullptr); !w.ok()) return w;
  *requeued = true;
  NotifyChange(tx, id);
  return absl::OkStatus();
}

// Whether job `id` is RUNNING under `lease`.
bool HoldsLease(Tx& tx, int64_t id, const JobLease& lease) {
  return !tx.exec_params(
                "SELECT 1 FROM jobs WHERE id = $1 AND owner = $2 AND generation = $3 AND state = "
                "$4",
                id, lease.owner, lease.generation, static_cast<int>(pb::JOB_STATE_RUNNING))
              .empty();
}

bool JobInState(Tx& tx, int64_t id, pb::JobState state) {
  return !tx.exec_params("SELECT 1 FROM jobs WHERE id = $1 AND state = $2", id,
                         static_cast<int>(state))
              .empty();
}

absl::StatusOr<std::pair<pb::Job, std::string>> JobOfRequest(Tx& tx,
                                                             const std::string& request_id) {
  const pqxx::result r = tx.exec_params(
      "SELECT id, data, COALESCE(request_fingerprint, ''::bytea) FROM jobs WHERE request_id = $1",
      request_id);
  if (r.empty()) return absl::NotFoundError("no job has this request_id");
  return std::pair{ParseJobRow(r[0][0].as<int64_t>(), BytesOf(r[0][1])), BytesOf(r[0][2])};
}

// --- The store ---

class PostgresStore final : public Store {
 public:
  PostgresStore(ParsedUri uri, const StoreOptions& options)
      : uri_(std::move(uri)),
        options_(options.postgres),
        lease_seconds_(absl::ToDoubleSeconds(std::max(options.lease, absl::ZeroDuration()))) {}
  ~PostgresStore() override;

  // Connects, migrates, adds the office domain.
  absl::Status Init();

  bool shared() const override { return true; }

  using Store::FinishJob;
  using Store::RecordProgress;

  absl::Status CreateDomain(const pb::Domain& domain) override;
  absl::StatusOr<pb::Domain> GetDomain(const std::string& id) override;
  absl::StatusOr<Page<pb::Domain>> ListDomains(int page_size, const std::string& after) override;
  absl::Status DeleteDomain(const std::string& id) override;
  absl::Status InsertPolicy(const pb::Policy& policy, const std::string& q_binary) override;
  absl::StatusOr<pb::Policy> GetPolicy(const std::string& id) override;
  absl::StatusOr<std::vector<std::optional<pb::Policy>>> FindPolicies(
      const std::vector<std::string>& ids) override;
  absl::StatusOr<std::string> GetPolicyTable(const std::string& id) override;
  absl::StatusOr<Page<pb::Policy>> ListPolicies(const PolicyFilter& filter, int page_size,
                                                const std::string& after) override;
  absl::Status DeletePolicy(const std::string& id) override;
  absl::StatusOr<std::vector<std::string>> PolicyIdsOfDomain(const std::string& domain_id) override;
  absl::StatusOr<pb::Job> InsertJob(NewJob job, bool* existed) override;
  absl::StatusOr<pb::Job> FindJobByRequestId(const std::string& request_id,
                                             const std::string& request_fingerprint) override;
  absl::StatusOr<pb::Job> GetJob(int64_t id) override;
  absl::StatusOr<Page<pb::Job>> ListJobs(pb::JobState state, int page_size,
                                         const std::string& after) override;
  absl::StatusOr<std::vector<int64_t>> JobIdsInState(pb::JobState state) override;
  absl::StatusOr<int64_t> CountActiveJobs() override;
  absl::StatusOr<ClaimedJob> ClaimJob(int64_t id, const std::string& owner) override;
  absl::StatusOr<std::optional<ClaimedJob>> ClaimNextJob(const std::string& owner) override;
  absl::StatusOr<bool> RecordProgress(const pb::Job& job, const JobLease& lease,
                                      const EventBatch& events, const std::string* checkpoint,
                                      int64_t checkpoint_sequence) override;
  absl::Status FinishJob(const pb::Job& job, const JobLease& lease, const EventBatch& events,
                         const pb::Policy* policy, const std::string* q_binary) override;
  absl::StatusOr<bool> RenewLease(int64_t id, const JobLease& lease) override;
  absl::Status ReleaseLease(int64_t id, const JobLease& lease) override;
  absl::StatusOr<std::vector<JobChange>> AwaitJobChanges(absl::Duration timeout,
                                                         bool* missed) override;
  absl::StatusOr<std::vector<int64_t>> InterruptRunningJobs() override;
  absl::StatusOr<pb::Job> CancelQueuedJob(int64_t id) override;
  absl::Status RequestCancel(int64_t id) override;
  absl::Status DeleteJob(int64_t id) override;
  absl::StatusOr<std::vector<EventBatch>> ReadEventBatches(int64_t job_id, int64_t after_sequence,
                                                           int max_rows) override;
  absl::StatusOr<int64_t> LastSequence(int64_t job_id) override;
  absl::StatusOr<JobRecord> GetJobRecord(int64_t id) override;
  absl::Status CopyInJob(const JobRecord& record, const std::vector<EventBatch>& events) override;
  absl::Status CopyInPolicy(const pb::Policy& policy, const std::string& q_binary) override;

 private:
  enum class Isolation {
    kRead,          // One statement, autocommit.
    kPerJob,        // READ COMMITTED; the body locks the job's row first.
    kSerializable,  // SERIALIZABLE.
  };
  using Body = std::function<absl::Status(Tx&)>;

  // Tells, on a new connection, whether a transaction whose COMMIT was in
  // doubt (the connection was lost before its answer) was committed.
  using CommitCheck = std::function<bool(Tx&)>;

  // Runs `body` in a transaction of `isolation` on a pooled connection,
  // committing when it returns OK and rolling back otherwise; again after a
  // serialization failure, a deadlock or a broken connection (see the
  // header). `body` may run more than once: it must set its outputs afresh.
  // With `committed`, a COMMIT in doubt is resolved by asking it (OK when it
  // was committed, `body` again when not); without, it is UNAVAILABLE.
  absl::Status Run(Isolation isolation, const Body& body, const CommitCheck* committed = nullptr);
  absl::Status Write(const Body& body) { return Run(Isolation::kSerializable, body); }
  absl::Status WriteJob(const Body& body, const CommitCheck* committed = nullptr) {
    return Run(Isolation::kPerJob, body, committed);
  }
  absl::Status Read(const Body& body) { return Run(Isolation::kRead, body); }

  absl::StatusOr<std::unique_ptr<pqxx::connection>> Connect();
  absl::StatusOr<std::unique_ptr<pqxx::connection>> Acquire();
  void Release(std::unique_ptr<pqxx::connection> conn);
  absl::Status Migrate();
  // OK when no prserver of schema 1 runs on the database, which then
  // cannot start until `tx` ends (it holds kSchema1ServerLock);
  // FAILED_PRECONDITION naming the one that runs.
  absl::Status Schema1ServerGone(Tx& tx);
  // Renews (or, with `release`, ends) a lease: see RenewLease.
  absl::StatusOr<bool> SetLease(int64_t id, const JobLease& lease, bool release);

  const ParsedUri uri_;
  const PostgresOptions options_;
  const double lease_seconds_;
  // AwaitJobChanges' own session, which LISTENs on kChangeChannel; null
  // until the first call and after it broke.
  absl::Mutex listen_mu_;
  std::unique_ptr<pqxx::connection> listen_conn_ ABSL_GUARDED_BY(listen_mu_);
  std::unique_ptr<pqxx::notification_receiver> receiver_ ABSL_GUARDED_BY(listen_mu_);
  std::vector<std::string> received_ ABSL_GUARDED_BY(listen_mu_);  // Payloads.
  absl::Mutex mu_;
  std::vector<std::unique_ptr<pqxx::connection>> idle_ ABSL_GUARDED_BY(mu_);
  int open_ ABSL_GUARDED_BY(mu_) = 0;  // Idle or in use.
};

PostgresStore::~PostgresStore() {
  {
    absl::MutexLock lock(&listen_mu_);
    receiver_.reset();
    listen_conn_.reset();
  }
  absl::MutexLock lock(&mu_);
  idle_.clear();
}

absl::StatusOr<std::unique_ptr<pqxx::connection>> PostgresStore::Connect() {
  try {
    auto conn = std::make_unique<pqxx::connection>(uri_.conninfo);
    pqxx::nontransaction session(*conn);
    if (options_.synchronous_commit) session.exec0("SET synchronous_commit = on");
    // A replica frozen (or cut off) in the middle of a transaction would
    // hold the job's row lock, and so the job, however long: PostgreSQL
    // ends such a session once it has idled a lease inside a transaction.
    // This server's transactions never wait on anything but the database.
    session.exec0(absl::StrCat("SET idle_in_transaction_session_timeout = ",
                               std::max<int64_t>(1000, std::llround(lease_seconds_ * 1000))));
    return conn;
  } catch (const std::exception& e) {
    return absl::UnavailableError(
        absl::StrCat("cannot connect to PostgreSQL at ", uri_.display, ": ", Trimmed(e.what())));
  }
}

absl::StatusOr<std::unique_ptr<pqxx::connection>> PostgresStore::Acquire() {
  {
    absl::MutexLock lock(&mu_);
    const auto available = [this]() ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_) {
      return !idle_.empty() || open_ < options_.max_connections;
    };
    mu_.Await(absl::Condition(&available));
    if (!idle_.empty()) {
      auto conn = std::move(idle_.back());
      idle_.pop_back();
      return conn;
    }
    ++open_;  // Reserved; connected below, outside the lock.
  }
  auto conn = Connect();
  if (!conn.ok()) {
    absl::MutexLock lock(&mu_);
    --open_;
  }
  return conn;
}

void PostgresStore::Release(std::unique_ptr<pqxx::connection> conn) {
  absl::MutexLock lock(&mu_);
  if (conn == nullptr || !conn->is_open()) {
    --open_;  // Dropped; the next Acquire connects anew.
    return;
  }
  idle_.push_back(std::move(conn));
}

absl::Status PostgresStore::Run(Isolation isolation, const Body& body,
                                const CommitCheck* committed) {
  const absl::Time deadline = absl::Now() + options_.retry_window;
  absl::BitGen random;
  bool in_doubt = false;  // The last attempt's COMMIT may have happened.
  for (int attempt = 1;; ++attempt) {
    absl::Status s;
    bool retry = false;
    auto conn = Acquire();
    if (!conn.ok()) {
      s = conn.status();
      retry = true;
    } else {
      try {
        if (in_doubt) {
          // Learn the last attempt's outcome first; run `body` again only
          // if it did not commit.
          pqxx::nontransaction check(**conn);
          if ((*committed)(check)) {
            Release(*std::move(conn));
            return absl::OkStatus();
          }
          in_doubt = false;
        }
        const auto run = [&](auto&& tx) {
          absl::Status result = body(tx);
          if (result.ok()) {
            tx.commit();
          } else {
            tx.abort();
          }
          return result;
        };
        switch (isolation) {
          case Isolation::kRead:
            s = run(pqxx::nontransaction(**conn));
            break;
          case Isolation::kPerJob:
            s = run(pqxx::transaction<pqxx::read_committed>(**conn));
            break;
          case Isolation::kSerializable:
            s = run(pqxx::transaction<pqxx::serializable>(**conn));
            break;
        }
      } catch (const pqxx::in_doubt_error& e) {
        s = absl::UnavailableError(
            absl::StrCat("the connection to PostgreSQL at ", uri_.display,
                         " was lost during COMMIT; the write may or may not have been committed: ",
                         Trimmed(e.what())));
        (*conn)->disconnect();
        in_doubt = retry = committed != nullptr;
      } catch (const pqxx::broken_connection& e) {
        s = absl::UnavailableError(absl::StrCat("lost the connection to PostgreSQL at ",
                                                uri_.display, ": ", Trimmed(e.what())));
        (*conn)->disconnect();
        retry = true;
      } catch (const pqxx::serialization_failure& e) {
        s = absl::UnavailableError(absl::StrCat("PostgreSQL: ", Trimmed(e.what())));
        retry = true;
      } catch (const pqxx::deadlock_detected& e) {
        s = absl::UnavailableError(absl::StrCat("PostgreSQL: ", Trimmed(e.what())));
        retry = true;
      } catch (const pqxx::sql_error& e) {
        s = FromSqlError(e);
        // A server going down answers 57P01 (admin shutdown) and closes.
        retry = absl::IsUnavailable(s);
      } catch (const std::exception& e) {
        s = absl::InternalError(absl::StrCat("PostgreSQL: ", Trimmed(e.what())));
      }
      Release(*std::move(conn));
    }
    if (!retry || absl::Now() >= deadline) return s;
    // Backoff: 1 ms doubling to 256 ms, randomized so retries spread out.
    const double ms = std::min(1 << std::min(attempt, 8), 256) * absl::Uniform(random, 0.5, 1.5);
    absl::SleepFor(absl::Milliseconds(ms));
  }
}

absl::Status PostgresStore::Schema1ServerGone(Tx& tx) {
  if (tx.exec_params1("SELECT pg_try_advisory_xact_lock($1)", kSchema1ServerLock)[0].as<bool>()) {
    return absl::OkStatus();
  }
  const pqxx::result holder = tx.exec_params(
      "SELECT a.application_name, a.pid FROM pg_locks l JOIN pg_stat_activity a"
      " ON a.pid = l.pid WHERE l.locktype = 'advisory' AND l.granted"
      " AND l.database = (SELECT oid FROM pg_database WHERE datname = current_database())"
      " AND l.classid::bigint = $1 AND l.objid::bigint = 1 AND l.objsubid = 1",
      kSchema1ServerLockClass);
  std::string who = "unknown";
  if (!holder.empty()) {
    who = absl::StrCat(holder[0][0].c_str(), ", PostgreSQL backend pid ", holder[0][1].c_str());
  }
  return absl::FailedPreconditionError(absl::StrCat(
      "database ", uri_.display, " is in use by a prserver of schema 1 (", who,
      "), which knows nothing of leases: stop it, then start this one, which upgrades the "
      "database to schema 2 and resumes its running jobs"));
}

absl::Status PostgresStore::Migrate() {
  int version = 0;
  absl::Status s = Write([&](Tx& tx) -> absl::Status {
    const pqxx::row found = tx.exec1(
        "SELECT to_regclass('schema_version') IS NOT NULL, to_regclass('jobs') IS NOT NULL");
    if (!found[0].as<bool>()) {
      if (found[1].as<bool>()) {
        return absl::FailedPreconditionError(
            absl::StrCat("database ", uri_.display,
                         " has a jobs table but no schema_version: it is not a prserver "
                         "database; give prserver a database of its own"));
      }
      version = 0;
      return absl::OkStatus();
    }
    const pqxx::result r = tx.exec("SELECT version FROM schema_version");
    if (r.size() != 1) {
      return absl::FailedPreconditionError(absl::StrCat(
          "database ", uri_.display, " has ", r.size(), " rows in schema_version instead of 1"));
    }
    version = r[0][0].as<int>();
    return absl::OkStatus();
  });
  if (!s.ok()) return s;
  if (version > kPostgresSchemaVersion) {
    return absl::FailedPreconditionError(absl::StrCat(
        "database ", uri_.display, " has schema version ", version, "; this prserver knows up to ",
        kPostgresSchemaVersion, ". Upgrade prserver."));
  }
  for (int v = version; v < kPostgresSchemaVersion; ++v) {
    s = Write([&](Tx& tx) -> absl::Status {
      if (v == 1) {
        if (auto free = Schema1ServerGone(tx); !free.ok()) return free;
      }
      tx.exec0(kMigrations[v]);
      tx.exec_params0("UPDATE schema_version SET version = $1", v + 1);
      return absl::OkStatus();
    });
    if (!s.ok()) {
      return absl::Status(s.code(), absl::StrCat("migrating ", uri_.display, " to schema ", v + 1,
                                                 ": ", s.message()));
    }
  }
  return absl::OkStatus();
}

absl::Status PostgresStore::Init() {
  if (auto s = Migrate(); !s.ok()) return s;
  const pb::Domain office = OfficeDomain();
  return Write([&](Tx& tx) {
    tx.exec_params(
        "INSERT INTO domains(id, builtin, data) VALUES('office', TRUE, $1)"
        " ON CONFLICT (id) DO NOTHING",
        Bytes(office.SerializeAsString()));
    return absl::OkStatus();
  });
}

// --- Domains ---

absl::Status PostgresStore::CreateDomain(const pb::Domain& domain) {
  const std::string id = domain.name().substr(std::string("domains/").size());
  return Write([&](Tx& tx) -> absl::Status {
    const pqxx::result r = tx.exec_params(
        "INSERT INTO domains(id, builtin, data) VALUES($1, FALSE, $2) ON CONFLICT (id) DO NOTHING",
        id, Bytes(domain.SerializeAsString()));
    if (r.affected_rows() == 0) {
      return absl::AlreadyExistsError(absl::StrCat(domain.name(), " already exists"));
    }
    return absl::OkStatus();
  });
}

absl::StatusOr<pb::Domain> PostgresStore::GetDomain(const std::string& id) {
  pb::Domain domain;
  absl::Status s = Read([&](Tx& tx) -> absl::Status {
    const pqxx::result r = tx.exec_params("SELECT data FROM domains WHERE id = $1", id);
    if (r.empty()) return absl::NotFoundError(absl::StrCat("domains/", id, " does not exist"));
    auto parsed = ParseBytes<pb::Domain>(BytesOf(r[0][0]), "domain");
    if (!parsed.ok()) return parsed.status();
    domain = *std::move(parsed);
    return absl::OkStatus();
  });
  if (!s.ok()) return s;
  return domain;
}

absl::StatusOr<Page<pb::Domain>> PostgresStore::ListDomains(int page_size,
                                                            const std::string& after) {
  absl::StatusOr<Page<pb::Domain>> page;
  absl::Status s = Read([&](Tx& tx) -> absl::Status {
    const pqxx::result r =
        tx.exec_params("SELECT id, data FROM domains WHERE id > $1 ORDER BY id LIMIT $2", after,
                       static_cast<int64_t>(page_size) + 1);
    page = PageOf<pb::Domain>(r, page_size, [](const std::string&, const std::string& bytes) {
      return ParseBytes<pb::Domain>(bytes, "domain");
    });
    return page.status();
  });
  if (!s.ok()) return s;
  return page;
}

absl::Status PostgresStore::DeleteDomain(const std::string& id) {
  return Write([&](Tx& tx) -> absl::Status {
    const pqxx::result r =
        tx.exec_params("SELECT builtin FROM domains WHERE id = $1 FOR UPDATE", id);
    if (r.empty()) return absl::NotFoundError(absl::StrCat("domains/", id, " does not exist"));
    if (r[0][0].as<bool>()) {
      return absl::FailedPreconditionError(
          absl::StrCat("domains/", id, " is built in and cannot be deleted"));
    }
    for (const char* table : {"policies", "jobs"}) {
      const int64_t n =
          tx.exec_params1(absl::StrCat("SELECT COUNT(*) FROM ", table, " WHERE domain_id = $1"),
                          id)[0]
              .as<int64_t>();
      if (n > 0) {
        return absl::FailedPreconditionError(
            absl::StrCat("domains/", id, " is used by ", n, " ", table, "; delete them first"));
      }
    }
    tx.exec_params("DELETE FROM domains WHERE id = $1", id);
    return absl::OkStatus();
  });
}

// --- Policies ---

absl::Status PostgresStore::InsertPolicy(const pb::Policy& policy, const std::string& q_binary) {
  if (absl::StartsWith(policy.name(), absl::StrCat("policies/", kJobPolicyPrefix))) {
    return absl::InvalidArgumentError(
        absl::StrCat("policy_id: ids starting with '", kJobPolicyPrefix,
                     "' are kept for the policies jobs learn; choose another"));
  }
  return Write([&](Tx& tx) { return InsertPolicyRow(tx, policy, q_binary); });
}

absl::StatusOr<pb::Policy> PostgresStore::GetPolicy(const std::string& id) {
  pb::Policy policy;
  absl::Status s = Read([&](Tx& tx) -> absl::Status {
    const pqxx::result r = tx.exec_params("SELECT meta FROM policies WHERE id = $1", id);
    if (r.empty()) return absl::NotFoundError(absl::StrCat("policies/", id, " does not exist"));
    auto parsed = ParseBytes<pb::Policy>(BytesOf(r[0][0]), "policy");
    if (!parsed.ok()) return parsed.status();
    policy = *std::move(parsed);
    return absl::OkStatus();
  });
  if (!s.ok()) return s;
  return policy;
}

absl::StatusOr<std::vector<std::optional<pb::Policy>>> PostgresStore::FindPolicies(
    const std::vector<std::string>& ids) {
  std::vector<std::optional<pb::Policy>> found;
  if (ids.empty()) return found;
  const std::string ids_json = JsonArray(ids);
  absl::Status s = Read([&](Tx& tx) -> absl::Status {
    const pqxx::result r = tx.exec_params(
        "SELECT id, meta FROM policies WHERE id IN (SELECT jsonb_array_elements_text($1::jsonb))",
        ids_json);
    PolicyRows rows(ids);
    for (const auto& row : r) {
      if (auto s = rows.Add(row[0].as<std::string>(), BytesOf(row[1])); !s.ok()) return s;
    }
    found = rows.InOrder();
    return absl::OkStatus();
  });
  if (!s.ok()) return s;
  return found;
}

absl::StatusOr<std::string> PostgresStore::GetPolicyTable(const std::string& id) {
  std::string bytes;
  absl::Status s = Read([&](Tx& tx) -> absl::Status {
    const pqxx::result r =
        tx.exec_params("SELECT q_table, checksum FROM policies WHERE id = $1", id);
    if (r.empty()) return absl::NotFoundError(absl::StrCat("policies/", id, " does not exist"));
    bytes = BytesOf(r[0][0]);
    if (QTableChecksum(bytes) != static_cast<uint32_t>(r[0][1].as<int64_t>())) {
      return absl::DataLossError(
          absl::StrCat("stored Q table of policies/", id, " fails its checksum"));
    }
    return absl::OkStatus();
  });
  if (!s.ok()) return s;
  return bytes;
}

absl::StatusOr<Page<pb::Policy>> PostgresStore::ListPolicies(const PolicyFilter& filter,
                                                             int page_size,
                                                             const std::string& after) {
  std::vector<std::string> params = {after};
  std::string sql = "SELECT id, meta FROM policies WHERE id > $1";
  const auto param = [&params](std::string value) {
    params.push_back(std::move(value));
    return absl::StrCat("$", params.size());
  };
  if (!filter.domain_id.empty())
    absl::StrAppend(&sql, " AND domain_id = ", param(filter.domain_id));
  if (!filter.goals_key.empty())
    absl::StrAppend(&sql, " AND goals_key = ", param(filter.goals_key));
  for (const auto& [k, v] : filter.labels) {
    const std::string key = param(k);
    absl::StrAppend(&sql, " AND labels ->> ", key, " = ", param(v));
  }
  absl::StrAppend(&sql, " ORDER BY id LIMIT ", param(std::to_string(int64_t{page_size} + 1)));
  absl::StatusOr<Page<pb::Policy>> page;
  absl::Status s = Read([&](Tx& tx) -> absl::Status {
    const pqxx::result r = tx.exec_params(sql, pqxx::prepare::make_dynamic_params(params));
    page = PageOf<pb::Policy>(r, page_size, [](const std::string&, const std::string& bytes) {
      return ParseBytes<pb::Policy>(bytes, "policy");
    });
    return page.status();
  });
  if (!s.ok()) return s;
  return page;
}

absl::Status PostgresStore::DeletePolicy(const std::string& id) {
  return Write([&](Tx& tx) -> absl::Status {
    const pqxx::result user = tx.exec_params(
        "SELECT j.id, j.state FROM job_candidates c JOIN jobs j ON j.id = c.job_id"
        " WHERE c.policy_id = $1 AND j.state IN (1, 2) ORDER BY j.id LIMIT 1",
        id);
    if (!user.empty()) {
      return absl::FailedPreconditionError(absl::StrCat(
          "policies/", id, " is a candidate of jobs/", user[0][0].as<int64_t>(), ", which is ",
          pb::JobState_Name(static_cast<pb::JobState>(user[0][1].as<int>())),
          "; cancel the job or wait for it to end"));
    }
    if (tx.exec_params("DELETE FROM policies WHERE id = $1", id).affected_rows() == 0) {
      return absl::NotFoundError(absl::StrCat("policies/", id, " does not exist"));
    }
    return absl::OkStatus();
  });
}

absl::StatusOr<std::vector<std::string>> PostgresStore::PolicyIdsOfDomain(
    const std::string& domain_id) {
  std::vector<std::string> ids;
  absl::Status s = Read([&](Tx& tx) -> absl::Status {
    ids.clear();
    const pqxx::result r =
        tx.exec_params("SELECT id FROM policies WHERE domain_id = $1 ORDER BY id", domain_id);
    for (const auto& row : r) ids.push_back(row[0].as<std::string>());
    return absl::OkStatus();
  });
  if (!s.ok()) return s;
  return ids;
}

// --- Jobs ---

absl::StatusOr<pb::Job> PostgresStore::InsertJob(NewJob in, bool* existed) {
  pb::Job job;
  absl::Status s = Write([&](Tx& tx) -> absl::Status {
    *existed = false;
    job = in.job;
    if (!in.request_id.empty()) {
      auto earlier = JobOfRequest(tx, in.request_id);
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
      if (PolicyExists(tx, explicit_id)) {
        return absl::AlreadyExistsError(
            absl::StrCat("spec.policy_id: policies/", explicit_id, " already exists"));
      }
      if (const int64_t reserved = JobReservingPolicy(tx, explicit_id, 0); reserved != 0) {
        return absl::AlreadyExistsError(absl::StrCat("spec.policy_id: policies/", explicit_id,
                                                     " is reserved for the policy jobs/", reserved,
                                                     " will learn"));
      }
    }
    const int64_t id =
        tx.exec1("UPDATE counters SET value = value + 1 WHERE name = 'jobs' RETURNING value")[0]
            .as<int64_t>();
    job.set_name(JobName(id));
    job.set_last_sequence(in.first_event.sequence());
    if (!job.spec().skip_library() && explicit_id.empty()) {
      job.mutable_spec()->set_policy_id(FreeDefaultPolicyId(tx, id));
    }
    // Checked here, atomically with the insert: a delete may have come
    // between validation and now.
    for (int i = 0; i < job.spec().candidate_policies_size(); ++i) {
      const std::string& name = job.spec().candidate_policies(i);
      if (!PolicyExists(tx, name.substr(std::string("policies/").size()))) {
        return absl::NotFoundError(
            absl::StrCat("spec.candidate_policies[", i, "]: ", name, " does not exist"));
      }
    }
    tx.exec_params(
        "INSERT INTO jobs(id, state, domain_id, request_id, request_fingerprint, policy_id, data)"
        " VALUES($1, $2, $3, NULLIF($4, ''), NULLIF($5, ''::bytea), NULLIF($6, ''), $7)",
        id, static_cast<int>(job.state()),
        job.spec().domain().substr(std::string("domains/").size()), in.request_id,
        Bytes(in.request_fingerprint), job.spec().skip_library() ? "" : job.spec().policy_id(),
        Bytes(job.SerializeAsString()));
    for (const std::string& name : job.spec().candidate_policies()) {
      tx.exec_params("INSERT INTO job_candidates(job_id, policy_id) VALUES($1, $2)", id,
                     name.substr(std::string("policies/").size()));
    }
    pb::JobEvent event = in.first_event;
    event.set_job(job.name());
    if (auto e = InsertEvents(tx, id, {event}); !e.ok()) return e;
    NotifyChange(tx, id);  // Wakes the claimers of every replica.
    return absl::OkStatus();
  });
  if (!s.ok()) return s;
  return job;
}

absl::StatusOr<pb::Job> PostgresStore::FindJobByRequestId(const std::string& request_id,
                                                          const std::string& request_fingerprint) {
  pb::Job job;
  absl::Status s = Read([&](Tx& tx) -> absl::Status {
    auto earlier = JobOfRequest(tx, request_id);
    if (!earlier.ok()) return earlier.status();
    job = earlier->first;
    return CheckFingerprint(earlier->first, earlier->second, request_id, request_fingerprint);
  });
  if (!s.ok()) return s;
  return job;
}

absl::StatusOr<pb::Job> PostgresStore::GetJob(int64_t id) {
  pb::Job job;
  absl::Status s = Read([&](Tx& tx) -> absl::Status {
    const pqxx::result r = tx.exec_params("SELECT data FROM jobs WHERE id = $1", id);
    if (r.empty()) return absl::NotFoundError(absl::StrCat(JobName(id), " does not exist"));
    job = ParseJobRow(id, BytesOf(r[0][0]));
    return absl::OkStatus();
  });
  if (!s.ok()) return s;
  return job;
}

absl::StatusOr<Page<pb::Job>> PostgresStore::ListJobs(pb::JobState state, int page_size,
                                                      const std::string& after) {
  int64_t after_id = 0;
  if (!after.empty() && !absl::SimpleAtoi(after, &after_id)) {
    return absl::InvalidArgumentError("page_token is not valid");
  }
  std::string sql = "SELECT id, data FROM jobs WHERE id > $1";
  std::vector<std::string> params = {std::to_string(after_id)};
  if (state != pb::JOB_STATE_UNSPECIFIED) {
    params.push_back(std::to_string(static_cast<int>(state)));
    absl::StrAppend(&sql, " AND state = $", params.size());
  }
  params.push_back(std::to_string(int64_t{page_size} + 1));
  absl::StrAppend(&sql, " ORDER BY id LIMIT $", params.size());
  absl::StatusOr<Page<pb::Job>> page;
  absl::Status s = Read([&](Tx& tx) -> absl::Status {
    const pqxx::result r = tx.exec_params(sql, pqxx::prepare::make_dynamic_params(params));
    page = PageOf<pb::Job>(
        r, page_size,
        [](const std::string& key, const std::string& bytes) -> absl::StatusOr<pb::Job> {
          int64_t id = 0;
          (void)absl::SimpleAtoi(key, &id);
          return ParseJobRow(id, bytes);
        });
    return page.status();
  });
  if (!s.ok()) return s;
  return page;
}

absl::StatusOr<std::vector<int64_t>> PostgresStore::JobIdsInState(pb::JobState state) {
  std::vector<int64_t> ids;
  absl::Status s = Read([&](Tx& tx) {
    ids = IdsInState(tx, state, /*lock=*/false);
    return absl::OkStatus();
  });
  if (!s.ok()) return s;
  return ids;
}

absl::StatusOr<int64_t> PostgresStore::CountActiveJobs() {
  int64_t n = 0;
  absl::Status s = Read([&](Tx& tx) {
    n = tx.exec_params1("SELECT COUNT(*) FROM jobs WHERE state IN ($1, $2)",
                        static_cast<int>(pb::JOB_STATE_QUEUED),
                        static_cast<int>(pb::JOB_STATE_RUNNING))[0]
            .as<int64_t>();
    return absl::OkStatus();
  });
  if (!s.ok()) return s;
  return n;
}

absl::StatusOr<Store::ClaimedJob> PostgresStore::ClaimJob(int64_t id, const std::string& owner) {
  ClaimedJob claimed;
  bool damaged = false;
  const CommitCheck committed = [&](Tx& tx) {
    return damaged ? JobInState(tx, id, pb::JOB_STATE_FAILED) : HoldsLease(tx, id, claimed.lease);
  };
  absl::Status s = WriteJob(
      [&](Tx& tx) {
        damaged = false;
        return ClaimInTransaction(tx, id, owner, lease_seconds_, &claimed, &damaged);
      },
      &committed);
  if (!s.ok()) return s;
  if (damaged) return absl::DataLossError(absl::StrCat(JobName(id), " does not parse"));
  return claimed;
}

absl::StatusOr<std::optional<Store::ClaimedJob>> PostgresStore::ClaimNextJob(
    const std::string& owner) {
  std::optional<ClaimedJob> claimed;
  // Without a claim to check, the attempt changed at most damaged rows, and
  // a second one is as good.
  const CommitCheck committed = [&](Tx& tx) {
    if (!claimed.has_value()) return false;
    auto id = JobIdFromName(claimed->job.name());
    return id.ok() && HoldsLease(tx, *id, claimed->lease);
  };
  absl::Status s = WriteJob(
      [&](Tx& tx) -> absl::Status {
        claimed.reset();
        for (;;) {
          // The oldest QUEUED row, or RUNNING row whose lease expired, that
          // no other transaction holds: concurrent claimers each take
          // another one, without waiting.
          const pqxx::result next = tx.exec_params(
              "SELECT id, state, COALESCE(owner, '') FROM jobs WHERE state = $1 OR (state = $2"
              " AND (lease_expires IS NULL OR lease_expires <= now()))"
              " ORDER BY id LIMIT 1 FOR UPDATE SKIP LOCKED",
              static_cast<int>(pb::JOB_STATE_QUEUED), static_cast<int>(pb::JOB_STATE_RUNNING));
          if (next.empty()) return absl::OkStatus();
          const int64_t id = next[0][0].as<int64_t>();
          if (next[0][1].as<int>() == pb::JOB_STATE_RUNNING) {
            // Its owner died or lost the database: interrupt it, as a
            // restart would, and claim it below.
            bool requeued = false;
            if (auto i = InterruptInTransaction(tx, id, &requeued); !i.ok()) return i;
            LogInfo(absl::StrCat(JobName(id), ": the lease of ", next[0][2].c_str(), " expired; ",
                                 requeued ? "resuming it" : "it ended instead"));
            if (!requeued) continue;
          }
          ClaimedJob job;
          bool damaged = false;
          if (auto c = ClaimInTransaction(tx, id, owner, lease_seconds_, &job, &damaged); !c.ok()) {
            return c;
          }
          if (!damaged) {
            claimed = std::move(job);
            return absl::OkStatus();
          }
        }
      },
      &committed);
  if (!s.ok()) return s;
  return claimed;
}

absl::StatusOr<bool> PostgresStore::RecordProgress(const pb::Job& job, const JobLease& lease,
                                                   const EventBatch& events,
                                                   const std::string* checkpoint,
                                                   int64_t checkpoint_sequence) {
  auto id = JobIdFromName(job.name());
  if (!id.ok()) return id.status();
  bool cancel_requested = false;
  // Its events are stored once: a doubtful attempt that stored them was
  // committed. One with no events only rewrites the row: again is as good.
  const CommitCheck committed = [&](Tx& tx) {
    return !events.empty() &&
           !tx.exec_params(
                  "SELECT 1 FROM job_event_batches WHERE job_id = $1 AND last_seq = $2"
                  " AND first_seq = $3",
                  *id, events.last_sequence(), events.first_sequence())
                .empty();
  };
  absl::Status s = WriteJob(
      [&](Tx& tx) -> absl::Status {
        auto row = ReadJobRow(tx, *id);
        if (!row.ok()) return row.status();
        if (auto l = CheckLease(*row, lease, job.name()); !l.ok()) return l;
        if (auto g = Guard(JobTransition::kProgress, *row, job.state(), job.name()); !g.ok())
          return g;
        cancel_requested = row->cancel_requested;
        if (auto w = WriteJobRow(tx, JobTransition::kProgress, *id, job, &lease); !w.ok()) return w;
        InsertEvents(tx, *id, events);
        if (!events.empty()) NotifyChange(tx, *id);
        if (checkpoint == nullptr) return absl::OkStatus();
        tx.exec_params(
            "INSERT INTO job_checkpoints(job_id, sequence, data) VALUES($1, $2, $3)"
            " ON CONFLICT (job_id) DO UPDATE SET sequence = EXCLUDED.sequence, data = "
            "EXCLUDED.data",
            *id, checkpoint_sequence, Bytes(*checkpoint));
        return absl::OkStatus();
      },
      &committed);
  if (!s.ok()) return s;
  return cancel_requested;
}

absl::Status PostgresStore::FinishJob(const pb::Job& job, const JobLease& lease,
                                      const EventBatch& events, const pb::Policy* policy,
                                      const std::string* q_binary) {
  auto id = JobIdFromName(job.name());
  if (!id.ok()) return id.status();
  // The row in the very terminal state written says the attempt committed.
  const std::string data = job.SerializeAsString();
  const CommitCheck committed = [&](Tx& tx) {
    return !tx.exec_params("SELECT 1 FROM jobs WHERE id = $1 AND state = $2 AND data = $3", *id,
                           static_cast<int>(job.state()), Bytes(data))
                .empty();
  };
  return WriteJob(
      [&](Tx& tx) -> absl::Status {
        auto row = ReadJobRow(tx, *id);
        if (!row.ok()) return row.status();
        if (auto l = CheckLease(*row, lease, job.name()); !l.ok()) return l;
        if (auto g = Guard(JobTransition::kFinish, *row, job.state(), job.name()); !g.ok())
          return g;
        if (job.state() != pb::JOB_STATE_CANCELLED && row->cancel_requested) {
          return absl::CancelledError(
              absl::StrCat(job.name(), " was cancelled before it could end"));
        }
        if (auto w = WriteJobRow(tx, JobTransition::kFinish, *id, job, &lease); !w.ok()) return w;
        InsertEvents(tx, *id, events);
        if (policy != nullptr) {
          if (auto p = InsertPolicyRow(tx, *policy, *q_binary, *id); !p.ok()) return p;
        }
        ReleaseJobResources(tx, *id);
        NotifyChange(tx, *id);
        return absl::OkStatus();
      },
      &committed);
}

absl::StatusOr<bool> PostgresStore::SetLease(int64_t id, const JobLease& lease, bool release) {
  bool cancel_requested = false;
  absl::Status s = WriteJob([&](Tx& tx) -> absl::Status {
    auto row = ReadJobRow(tx, id);
    if (!row.ok()) return row.status();
    if (auto l = CheckLease(*row, lease, JobName(id)); !l.ok()) return l;
    const JobTransition transition =
        release ? JobTransition::kReleaseLease : JobTransition::kRenewLease;
    if (auto g = Guard(transition, *row, pb::JOB_STATE_RUNNING, JobName(id)); !g.ok()) {
      return absl::AbortedError(g.message());  // It ended: the run is stale.
    }
    cancel_requested = row->cancel_requested;
    tx.exec_params(
        "UPDATE jobs SET lease_expires = now() + make_interval(secs => $1) WHERE id = $2",
        release ? 0.0 : lease_seconds_, id);
    if (release) NotifyChange(tx, id);  // Claimers elsewhere resume it now.
    return absl::OkStatus();
  });
  if (!s.ok()) return s;
  return cancel_requested;
}

absl::StatusOr<bool> PostgresStore::RenewLease(int64_t id, const JobLease& lease) {
  return SetLease(id, lease, /*release=*/false);
}

absl::Status PostgresStore::ReleaseLease(int64_t id, const JobLease& lease) {
  return SetLease(id, lease, /*release=*/true).status();
}

namespace {

// Keeps the payloads of kChangeChannel's notifications.
class ChangeReceiver final : public pqxx::notification_receiver {
 public:
  ChangeReceiver(pqxx::connection_base& conn, std::vector<std::string>& into)
      : pqxx::notification_receiver(conn, kChangeChannel), into_(into) {}
  void operator()(const std::string& payload, int) override { into_.push_back(payload); }

 private:
  std::vector<std::string>& into_;
};

}  // namespace

absl::StatusOr<std::vector<JobChange>> PostgresStore::AwaitJobChanges(absl::Duration timeout,
                                                                      bool* missed) {
  absl::MutexLock lock(&listen_mu_);
  *missed = false;
  if (listen_conn_ == nullptr) {
    auto conn = Connect();
    if (!conn.ok()) {
      // Not reachable: wait as a call that heard nothing would, so callers
      // that loop do not spin.
      absl::SleepFor(timeout);
      return conn.status();
    }
    try {
      listen_conn_ = *std::move(conn);
      receiver_ = std::make_unique<ChangeReceiver>(*listen_conn_, received_);
      // LISTEN is issued when the receiver registers; a change committed
      // before it may be unheard.
      listen_conn_->get_notifs();
    } catch (const std::exception& e) {
      receiver_.reset();
      listen_conn_.reset();
      absl::SleepFor(timeout);
      return absl::UnavailableError(
          absl::StrCat("cannot LISTEN on PostgreSQL at ", uri_.display, ": ", Trimmed(e.what())));
    }
    *missed = true;
  }
  try {
    if (received_.empty()) {
      const int64_t micros = std::max<int64_t>(0, absl::ToInt64Microseconds(timeout));
      listen_conn_->await_notification(micros / 1000000, micros % 1000000);
    }
    listen_conn_->get_notifs();
    if (!listen_conn_->is_open()) throw pqxx::broken_connection("the LISTEN session closed");
  } catch (const std::exception& e) {
    // A database restart or a lost socket: listen again on the next call,
    // which says that changes may have been missed.
    receiver_.reset();
    listen_conn_.reset();
    received_.clear();
    return absl::UnavailableError(absl::StrCat("lost the LISTEN session to PostgreSQL at ",
                                               uri_.display, ": ", Trimmed(e.what())));
  }
  std::vector<JobChange> changes;
  changes.reserve(received_.size());
  for (const std::string& payload : received_) {
    if (auto change = ParseChange(payload)) changes.push_back(*std::move(change));
  }
  received_.clear();
  return changes;
}

absl::StatusOr<std::vector<int64_t>> PostgresStore::InterruptRunningJobs() {
  std::vector<int64_t> requeued_ids;
  absl::Status s = Write([&](Tx& tx) -> absl::Status {
    requeued_ids.clear();
    for (const int64_t id : IdsInState(tx, pb::JOB_STATE_RUNNING, /*lock=*/true)) {
      bool requeued = false;
      if (auto i = InterruptInTransaction(tx, id, &requeued); !i.ok()) return i;
      if (requeued) requeued_ids.push_back(id);
    }
    for (const int64_t id : IdsInState(tx, pb::JOB_STATE_QUEUED, /*lock=*/true)) {
      auto row = ReadJobRow(tx, id);
      if (!row.ok()) return row.status();
      pb::Job job;
      if (ParseJobData(id, row->data, &job)) continue;
      if (auto m = MarkDamaged(tx, id, *row); !m.ok()) return m;
    }
    return absl::OkStatus();
  });
  if (!s.ok()) return s;
  return requeued_ids;
}

absl::StatusOr<pb::Job> PostgresStore::CancelQueuedJob(int64_t id) {
  pb::Job job;
  bool damaged = false;
  absl::Status s = WriteJob([&](Tx& tx) -> absl::Status {
    damaged = false;
    job.Clear();
    auto row = ReadJobRow(tx, id);
    if (!row.ok()) return row.status();
    if (auto g = Guard(JobTransition::kCancelQueued, *row, pb::JOB_STATE_CANCELLED, JobName(id));
        !g.ok()) {
      return g;
    }
    if (!ParseJobData(id, row->data, &job)) {
      damaged = true;
      return MarkDamaged(tx, id, *row);
    }
    const pb::JobEvent event =
        EndEvent(tx, job, id, pb::JOB_STATE_CANCELLED, "cancelled by request while queued");
    if (auto w = WriteJobRow(tx, JobTransition::kCancelQueued, id, job, nullptr); !w.ok()) return w;
    ReleaseJobResources(tx, id);
    if (auto e = InsertEvents(tx, id, {event}); !e.ok()) return e;
    NotifyChange(tx, id);
    return absl::OkStatus();
  });
  if (!s.ok()) return s;
  if (damaged) return absl::DataLossError(absl::StrCat(JobName(id), " does not parse"));
  return job;
}

absl::Status PostgresStore::RequestCancel(int64_t id) {
  return WriteJob([&](Tx& tx) -> absl::Status {
    auto row = ReadJobRow(tx, id);
    if (!row.ok()) return row.status();
    if (auto g = Guard(JobTransition::kRequestCancel, *row, pb::JOB_STATE_RUNNING, JobName(id));
        !g.ok()) {
      return g;
    }
    tx.exec_params(
        absl::StrCat("UPDATE jobs SET cancel_requested = TRUE WHERE id = $1 AND state IN ",
                     FromStatesSql(JobTransition::kRequestCancel)),
        id);
    // Its owner, on whichever replica, hears of it at once.
    NotifyChange(tx, id);
    return absl::OkStatus();
  });
}

absl::Status PostgresStore::DeleteJob(int64_t id) {
  return WriteJob([&](Tx& tx) -> absl::Status {
    const pqxx::result r = tx.exec_params("SELECT state FROM jobs WHERE id = $1 FOR UPDATE", id);
    if (r.empty()) return absl::NotFoundError(absl::StrCat("jobs/", id, " does not exist"));
    const auto state = static_cast<pb::JobState>(r[0][0].as<int>());
    if (!IsTerminal(state)) {
      return absl::FailedPreconditionError(absl::StrCat(
          "jobs/", id, " is ", pb::JobState_Name(state), "; cancel it before deleting it"));
    }
    tx.exec_params("DELETE FROM jobs WHERE id = $1", id);
    return absl::OkStatus();
  });
}

absl::StatusOr<std::vector<EventBatch>> PostgresStore::ReadEventBatches(int64_t job_id,
                                                                        int64_t after_sequence,
                                                                        int max_rows) {
  std::vector<EventBatch> batches;
  absl::Status s = Read([&](Tx& tx) -> absl::Status {
    batches.clear();
    const pqxx::result r = tx.exec_params(
        "SELECT first_seq, last_seq, format, data FROM job_event_batches"
        " WHERE job_id = $1 AND last_seq > $2 ORDER BY last_seq LIMIT $3",
        job_id, after_sequence, max_rows);
    for (const auto& row : r) {
      auto batch = DecodeEventRow(row[0].as<int64_t>(), row[1].as<int64_t>(), row[2].as<int64_t>(),
                                  BytesOf(row[3]));
      if (!batch.ok()) {
        return absl::DataLossError(absl::StrCat(JobName(job_id), ": ", batch.status().message()));
      }
      batches.push_back(*std::move(batch));
    }
    return absl::OkStatus();
  });
  if (!s.ok()) return s;
  return batches;
}

absl::StatusOr<int64_t> PostgresStore::LastSequence(int64_t job_id) {
  int64_t last = 0;
  absl::Status s = Read([&](Tx& tx) {
    last = StoredLastSequence(tx, job_id);
    return absl::OkStatus();
  });
  if (!s.ok()) return s;
  return last;
}

// --- Moving a library ---

// NOT_FOUND unless domain `id` exists.
absl::Status DomainExists(Tx& tx, const std::string& id) {
  if (tx.exec_params("SELECT 1 FROM domains WHERE id = $1", id).empty()) {
    return absl::NotFoundError(absl::StrCat("domains/", id, " does not exist"));
  }
  return absl::OkStatus();
}

absl::StatusOr<Store::JobRecord> PostgresStore::GetJobRecord(int64_t id) {
  JobRecord record;
  absl::Status s = Read([&](Tx& tx) -> absl::Status {
    record = JobRecord();
    const pqxx::result r = tx.exec_params(
        "SELECT data, domain_id, COALESCE(request_id, ''), COALESCE(request_fingerprint,"
        " ''::bytea), COALESCE(damaged_data, ''::bytea) FROM jobs WHERE id = $1",
        id);
    if (r.empty()) return absl::NotFoundError(absl::StrCat(JobName(id), " does not exist"));
    if (!ParseJobData(id, BytesOf(r[0][0]), &record.job)) {
      return absl::DataLossError(absl::StrCat(JobName(id), ": the stored job does not parse"));
    }
    record.domain_id = r[0][1].as<std::string>();
    record.request_id = r[0][2].as<std::string>();
    record.request_fingerprint = BytesOf(r[0][3]);
    record.damaged_data = BytesOf(r[0][4]);
    return absl::OkStatus();
  });
  if (!s.ok()) return s;
  return record;
}

absl::Status PostgresStore::CopyInJob(const JobRecord& record,
                                      const std::vector<EventBatch>& events) {
  auto id = CheckCopiedJob(record.job, events);
  if (!id.ok()) return id.status();
  return Write([&](Tx& tx) -> absl::Status {
    if (auto d = DomainExists(tx, record.domain_id); !d.ok()) return d;
    if (!tx.exec_params("SELECT 1 FROM jobs WHERE id = $1", *id).empty()) {
      return absl::AlreadyExistsError(absl::StrCat(record.job.name(), " already exists"));
    }
    // The counter is the highest id this database ever gave.
    if (*id <= tx.exec1("SELECT value FROM counters WHERE name = 'jobs'")[0].as<int64_t>()) {
      return absl::FailedPreconditionError(
          absl::StrCat(record.job.name(),
                       " was a job of this database that was deleted; ids "
                       "are never given twice"));
    }
    if (!record.request_id.empty()) {
      auto earlier = JobOfRequest(tx, record.request_id);
      if (earlier.ok()) {
        return absl::AlreadyExistsError(absl::StrCat("the request_id of ", record.job.name(),
                                                     " is taken by ", earlier->first.name()));
      }
      if (!absl::IsNotFound(earlier.status())) return earlier.status();
    }
    tx.exec_params(
        "INSERT INTO jobs(id, state, domain_id, request_id, request_fingerprint, data,"
        " damaged_data) VALUES($1, $2, $3, NULLIF($4, ''), NULLIF($5, ''::bytea), $6,"
        " NULLIF($7, ''::bytea))",
        *id, static_cast<int>(record.job.state()), record.domain_id, record.request_id,
        Bytes(record.request_fingerprint), Bytes(record.job.SerializeAsString()),
        Bytes(record.damaged_data));
    tx.exec_params("UPDATE counters SET value = $1 WHERE name = 'jobs'", *id);
    for (const EventBatch& batch : events) InsertEvents(tx, *id, batch);
    return absl::OkStatus();
  });
}

absl::Status PostgresStore::CopyInPolicy(const pb::Policy& policy, const std::string& q_binary) {
  if (auto c = CheckCopiedPolicy(policy, q_binary); !c.ok()) return c;
  return Write([&](Tx& tx) -> absl::Status {
    if (auto d = DomainExists(tx, policy.domain().substr(std::string("domains/").size()));
        !d.ok()) {
      return d;
    }
    return InsertPolicyRow(tx, policy, q_binary);
  });
}

}  // namespace

absl::StatusOr<std::string> PostgresDisplayName(const std::string& uri) {
  auto parsed = ParseUri(uri, {});
  if (!parsed.ok()) return parsed.status();
  return parsed->display;
}

absl::StatusOr<std::vector<std::string>> OtherPrserversOnDatabase(const std::string& uri) {
  auto parsed = ParseUri(uri, {});
  if (!parsed.ok()) return parsed.status();
  try {
    pqxx::connection conn(parsed->conninfo);
    pqxx::nontransaction tx(conn);
    // This session's application_name is this process's, as every session
    // of its stores has.
    const pqxx::result r = tx.exec(
        "SELECT DISTINCT application_name FROM pg_stat_activity"
        " WHERE datname = current_database() AND application_name LIKE 'prserver %'"
        " AND application_name <> current_setting('application_name') ORDER BY 1");
    std::vector<std::string> names;
    names.reserve(r.size());
    for (const auto& row : r) names.push_back(row[0].as<std::string>());
    return names;
  } catch (const pqxx::sql_error& e) {
    return FromSqlError(e);
  } catch (const std::exception& e) {
    return absl::UnavailableError(
        absl::StrCat("cannot connect to PostgreSQL at ", parsed->display, ": ", Trimmed(e.what())));
  }
}

absl::StatusOr<std::unique_ptr<Store>> OpenPostgresStore(const std::string& uri,
                                                         const StoreOptions& options) {
  if (options.postgres.max_connections < 1) {
    return absl::InvalidArgumentError("at least one PostgreSQL connection is needed");
  }
  auto parsed = ParseUri(uri, options.postgres);
  if (!parsed.ok()) return parsed.status();
  auto store = std::make_unique<PostgresStore>(*std::move(parsed), options);
  if (auto s = store->Init(); !s.ok()) return s;
  return store;
}

}  // namespace policy_reuse::server
