// The store contract: the persistent state of the service (domains, the
// policy library, jobs with the queue, every job event), whatever holds it.
// Two backends implement it with the same semantics, and one contract test
// suite (tests/postgres/store_contract_test.cc) runs every test against both:
//   - SqliteStore (sqlite_store.h): one SQLite file, the embedded default.
//   - PostgresStore (postgres_store.h): a PostgreSQL database, for a library
//     shared beyond one machine.
// Store::Open picks one from the --db text.
//
// Transactions. Every method is one transaction of the backend: it happens
// whole or not at all, and a crash at any point leaves either all of it or
// none. Writes are serializable: the result is as if the writes of every
// thread and every process had happened one at a time, in some order
// (SQLite: one writer connection, BEGIN IMMEDIATE; PostgreSQL: SERIALIZABLE
// transactions, run again when the database reports a serialization
// failure or a deadlock, so a caller never sees either). A read sees only
// committed writes. The units that are atomic together:
//   - InsertJob: the job row, its first event, the reservation of the id of
//     the policy it will learn, the hold on its candidates.
//   - ClaimJob / ClaimNextJob: QUEUED -> RUNNING, the new lease, the RUNNING
//     event of a first claim, reading the checkpoint.
//   - RecordProgress: the job row, its events, the checkpoint.
//   - FinishJob: the terminal row, the last events, the learned policy, the
//     release of the checkpoint, the reservation and the candidates.
//   - CancelQueuedJob, InterruptRunningJobs (all jobs at once), and marking a
//     damaged row FAILED with its terminal event.
// Events are append-only; ReadEvents may read in several steps and stays
// consistent because stored events never change.
//
// Errors: every method answers OK or one of these, and only these mean what
// they say here:
//   NOT_FOUND           the named domain, policy or job does not exist.
//   ALREADY_EXISTS      the name is taken (or a policy id is reserved by a
//                       job that will learn it).
//   INVALID_ARGUMENT    ids that start with "job-" for imports and explicit
//                       policy ids; a request_id reused for another request;
//                       a page key not from this list.
//   FAILED_PRECONDITION a job transition from a state it does not start
//                       from (job_lifecycle.h); deleting what is in use or
//                       built in; at Open: the SQLite file is in use by
//                       another prserver, or the database has a schema
//                       newer than this binary.
//   ABORTED             a lease that is no longer the job's (a stale run):
//                       nothing was written and the caller must stop.
//   CANCELLED           FinishJob of a job whose cancel was requested, other
//                       than as CANCELLED: nothing was written.
//   DATA_LOSS           stored bytes do not parse or fail their checksum.
//   UNAVAILABLE         the database cannot be reached or stays busy; the
//                       write did not happen, except when the connection
//                       was lost during COMMIT (the message says so), when
//                       it may have.
//   RESOURCE_EXHAUSTED  the database's disk is full.
//   INTERNAL            anything else (a bug, an unexpected database error).
//
// Leases: the owner of a RUNNING job's run is (owner id, generation), set by
// a claim, which increments the generation. Every write of the owner is
// conditional on both, so a run that lost the job can never write (ABORTED).
//   - SQLite is one server's: an flock on the file, released by the system
//     when the process dies, keeps out a second one, so a lease lasts as long
//     as the process, and InterruptRunningJobs at start-up re-queues every
//     RUNNING job (none can be running elsewhere).
//   - PostgreSQL is shared by any number of prserver replicas (shared() is
//     true). A lease also has an expiry, StoreOptions.lease after the claim
//     or the latest RenewLease (the database's clock, so replicas' clocks do
//     not matter). ClaimNextJob takes, besides QUEUED jobs, RUNNING jobs
//     whose lease expired: their owner died or lost the database. Such a
//     reclaim is an interrupt (restarts + 1; or the job ends CANCELLED when
//     its cancel was requested) and a claim in one transaction, so the job
//     resumes from its checkpoint as after a restart. The stale owner's
//     writes then fail on the generation, whatever its clock says.
//     InterruptRunningJobs must not be called (it would take running jobs
//     from live replicas). Every committed job change is announced to every
//     replica (AwaitJobChanges: LISTEN/NOTIFY), so that watchers and cancels
//     work from any replica.
//
// Thread safety: every method may be called from any number of threads at
// once. Job ids increase and are never reused.
#ifndef POLICY_REUSE_SERVER_STORE_H_
#define POLICY_REUSE_SERVER_STORE_H_

#include <cstdint>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/time/time.h"
#include "policyreuse/v1/policy_reuse.pb.h"
#include "server/event_batch.h"
#include "server/job_lifecycle.h"
#include "server/sqlite.h"

namespace policy_reuse::server {

namespace pb = ::policyreuse::v1;

// Ids of policies that jobs learn by default ("job-{n}") are the jobs':
// neither imports nor explicit spec.policy_id may take one.
inline constexpr char kJobPolicyPrefix[] = "job-";
std::string DefaultPolicyId(int64_t job_id);

template <typename T>
struct Page {
  std::vector<T> items;
  std::string next_key;  // Empty on the last page.
};

struct PolicyFilter {
  std::string domain_id;  // Empty: any.
  std::string goals_key;  // Empty: any. See GoalsKey().
  std::map<std::string, std::string> labels;
};

struct PostgresOptions {
  // Most connections open at once (every read and write takes one while it
  // runs); a call beyond them waits for one to be returned.
  int max_connections = 8;
  // How long connecting may take before Open (or a reconnect) gives up.
  absl::Duration connect_timeout = absl::Seconds(10);
  // Sets synchronous_commit = on for this server's sessions (--durability
  // full); otherwise the database's own setting holds.
  bool synchronous_commit = false;
  // How long a transaction is tried again while the database cannot be
  // reached (a restart, a crash) or reports a serialization failure, before
  // the call fails UNAVAILABLE. Long enough to ride out a restart; a call
  // made while the database stays down waits this long for its answer.
  absl::Duration retry_window = absl::Seconds(10);
};

// How long a lease holds a job for its owner without a renewal, by default
// (prserver's --lease_seconds). Owners renew every third of it
// (HeartbeatInterval), so two renewals in a row may fail before the lease
// is lost.
inline constexpr absl::Duration kDefaultLease = absl::Seconds(10);
inline absl::Duration HeartbeatInterval(absl::Duration lease) { return lease / 3; }

struct StoreOptions {
  SqliteOptions sqlite;  // SQLite only.
  // SQLite only: most reader connections open at once; a read beyond them
  // waits for one to be returned (each holds file descriptors and a page
  // cache).
  int max_readers = 8;
  PostgresOptions postgres;  // PostgreSQL only.
  // Shared stores (PostgreSQL) only: how long a claim or a renewal holds a
  // job for its owner. Zero makes every lease expire at once (tests).
  absl::Duration lease = kDefaultLease;
};

// A committed change of a job, as AwaitJobChanges announces it.
struct JobChange {
  int64_t job_id = 0;
  pb::JobState state = pb::JOB_STATE_UNSPECIFIED;
  int64_t last_sequence = 0;  // Of the events stored by then.
  bool cancel_requested = false;
  std::string owner;  // The lease's owner, if it ever had one.
};

// A canonical text form of a goal set, order-insensitive: "x,y;x,y" sorted.
std::string GoalsKey(const pb::Task& task);

// True when `db` names a PostgreSQL database (a libpq URI,
// postgresql://... or postgres://...) rather than a SQLite file.
bool IsPostgresUri(const std::string& db);

class Store {
 public:
  virtual ~Store() = default;
  Store(const Store&) = delete;
  Store& operator=(const Store&) = delete;

  // Opens `db`: a libpq URI postgresql://user@host:port/dbname (PostgreSQL;
  // the password only from PGPASSFILE or PGPASSWORD, INVALID_ARGUMENT when
  // the URI holds one) or else the path of a SQLite file, created if
  // missing. Applies the backend's migrations and makes sure the built-in
  // office domain exists. FAILED_PRECONDITION when another prserver has the
  // database open or its schema is newer than this binary knows; UNAVAILABLE
  // when PostgreSQL cannot be reached.
  static absl::StatusOr<std::unique_ptr<Store>> Open(const std::string& db,
                                                     const StoreOptions& options = {});

  // True when other prserver processes may use the database at the same
  // time (PostgreSQL): see Leases above.
  virtual bool shared() const = 0;

  // --- Domains ---
  virtual absl::Status CreateDomain(const pb::Domain& domain) = 0;  // name = domains/{id}
  virtual absl::StatusOr<pb::Domain> GetDomain(const std::string& id) = 0;
  virtual absl::StatusOr<Page<pb::Domain>> ListDomains(int page_size, const std::string& after) = 0;
  // FAILED_PRECONDITION for the built-in domain and one that policies or
  // jobs use.
  virtual absl::Status DeleteDomain(const std::string& id) = 0;

  // --- Policies ---
  // `policy` holds BASIC metadata; `q_binary` the PRQT encoding. The store
  // sets the checksum (QTableChecksum of the bytes it stores). Ids that
  // start with kJobPolicyPrefix are INVALID_ARGUMENT; ids reserved by a job
  // ALREADY_EXISTS.
  virtual absl::Status InsertPolicy(const pb::Policy& policy, const std::string& q_binary) = 0;
  virtual absl::StatusOr<pb::Policy> GetPolicy(const std::string& id) = 0;
  // The metadata of each of `ids`, read together (one statement): an entry
  // per id, in the order given, empty where no policy has that id (a
  // missing id is not an error). For a job's candidates, at submission and
  // before it runs: one read rather than one a candidate.
  virtual absl::StatusOr<std::vector<std::optional<pb::Policy>>> FindPolicies(
      const std::vector<std::string>& ids) = 0;
  // The PRQT bytes, checked against the stored checksum (DATA_LOSS).
  virtual absl::StatusOr<std::string> GetPolicyTable(const std::string& id) = 0;
  virtual absl::StatusOr<Page<pb::Policy>> ListPolicies(const PolicyFilter& filter, int page_size,
                                                        const std::string& after) = 0;
  // FAILED_PRECONDITION while a QUEUED or RUNNING job has it as a candidate.
  virtual absl::Status DeletePolicy(const std::string& id) = 0;
  // Ids of every policy of a domain, in id order.
  virtual absl::StatusOr<std::vector<std::string>> PolicyIdsOfDomain(
      const std::string& domain_id) = 0;

  // --- Jobs (transitions: see job_lifecycle.h) ---

  struct NewJob {
    pb::Job job;  // QUEUED, spec normalized; name and sequence filled in here.
    pb::JobEvent first_event;
    // Optional idempotency key, and the request it came with
    // (deterministically serialized) to tell a retry from a reuse.
    std::string request_id;
    std::string request_fingerprint;
  };
  // submit: inserts a job with its first event, reserving the id of the
  // policy it will learn (spec.policy_id, or DefaultPolicyId, which is
  // written into the spec) unless spec.skip_library. ALREADY_EXISTS when an
  // explicit id is taken by a policy or reserved by another job (a default
  // id that an old database already holds gets a "-{k}" suffix); NOT_FOUND
  // naming the field for a candidate that is gone. With a request_id
  // already used, returns that job and sets `*existed` (INVALID_ARGUMENT when
  // it came with a different request).
  virtual absl::StatusOr<pb::Job> InsertJob(NewJob job, bool* existed) = 0;
  // The job submitted with `request_id`, checked against the fingerprint as
  // InsertJob does; NOT_FOUND when none was.
  virtual absl::StatusOr<pb::Job> FindJobByRequestId(const std::string& request_id,
                                                     const std::string& request_fingerprint) = 0;

  // A job row that does not parse reads as a FAILED job whose error starts
  // with "DATA_LOSS", so one corrupt row never fails a page.
  virtual absl::StatusOr<pb::Job> GetJob(int64_t id) = 0;
  virtual absl::StatusOr<Page<pb::Job>> ListJobs(pb::JobState state, int page_size,
                                                 const std::string& after) = 0;
  // In id order.
  virtual absl::StatusOr<std::vector<int64_t>> JobIdsInState(pb::JobState state) = 0;
  // The QUEUED and RUNNING jobs, counted in one statement, so in one
  // snapshot: a job claimed meanwhile is counted once, and a job whose end
  // is committed not at all (what --queue_limit bounds on a shared store).
  virtual absl::StatusOr<int64_t> CountActiveJobs() = 0;

  struct ClaimedJob {
    pb::Job job;  // As stored, now RUNNING.
    JobLease lease;
    int64_t last_sequence = 0;  // Of the events stored so far.
    // The latest checkpoint, if any.
    std::optional<std::string> checkpoint;
  };
  // claim: QUEUED -> RUNNING owned by `owner` under a new generation. The
  // first claim appends the RUNNING event (sequence 2) and sets start_time.
  // FAILED_PRECONDITION when the job is no longer QUEUED; DATA_LOSS (after
  // marking the job FAILED) when its row does not parse.
  virtual absl::StatusOr<ClaimedJob> ClaimJob(int64_t id, const std::string& owner) = 0;
  // claim of the oldest QUEUED job that no other transaction is claiming
  // (PostgreSQL: SELECT ... FOR UPDATE SKIP LOCKED, so concurrent claimers
  // never wait on each other and never get the same job); nullopt when
  // there is none. Rows that do not parse on the way are marked FAILED. On
  // a shared store a RUNNING job whose lease expired counts as queued: it is
  // interrupted and claimed in the same transaction (or, when its cancel was
  // requested, ends CANCELLED and the search goes on).
  virtual absl::StatusOr<std::optional<ClaimedJob>> ClaimNextJob(const std::string& owner) = 0;
  // renew (the owner's heartbeat): the lease holds for StoreOptions.lease
  // from now. Returns whether a cancel was requested. ABORTED when the lease
  // is no longer the job's (reclaimed by another replica, or the job ended):
  // the run must stop writing. SQLite: only the check (its leases do not
  // expire).
  virtual absl::StatusOr<bool> RenewLease(int64_t id, const JobLease& lease) = 0;
  // release (an owner that stops without ending the job, at shutdown): the
  // lease expires now, so any replica's next ClaimNextJob resumes the job.
  // ABORTED as RenewLease. SQLite: only the check (the next start resumes
  // it).
  virtual absl::Status ReleaseLease(int64_t id, const JobLease& lease) = 0;
  // The job changes committed since the last call, by any process on the
  // database, in commit order; waits up to `timeout` for one when there is
  // none. Sets `*missed` when changes may have been missed meanwhile (the
  // listening connection was lost and made again, or this is the first
  // call): the caller must read again what it follows from the store.
  // UNAVAILABLE while the database cannot be reached (after waiting about
  // `timeout`); UNIMPLEMENTED on a store that is not shared(). One thread
  // at a time.
  virtual absl::StatusOr<std::vector<JobChange>> AwaitJobChanges(absl::Duration timeout,
                                                                 bool* missed) = 0;
  // progress: replaces the row with `job`, appends `events` and, when given,
  // replaces the checkpoint (covering events up to `checkpoint_sequence`),
  // atomically. Returns whether a cancel was requested.
  absl::StatusOr<bool> RecordProgress(const pb::Job& job, const JobLease& lease,
                                      const std::vector<pb::JobEvent>& events,
                                      const std::string* checkpoint = nullptr,
                                      int64_t checkpoint_sequence = 0);
  virtual absl::StatusOr<bool> RecordProgress(const pb::Job& job, const JobLease& lease,
                                              const EventBatch& events,
                                              const std::string* checkpoint = nullptr,
                                              int64_t checkpoint_sequence = 0) = 0;
  // finish: `job` in its terminal state with its last events and, on
  // success, its learned policy (under the reserved id), atomically; the
  // checkpoint goes, and the policy id's reservation ends (the policy, if
  // any, now holds the id). CANCELLED, writing nothing, when `job` is not
  // CANCELLED but a cancel was requested: the caller finishes it CANCELLED
  // instead.
  absl::Status FinishJob(const pb::Job& job, const JobLease& lease,
                         const std::vector<pb::JobEvent>& events,
                         const pb::Policy* policy = nullptr, const std::string* q_binary = nullptr);
  virtual absl::Status FinishJob(const pb::Job& job, const JobLease& lease,
                                 const EventBatch& events, const pb::Policy* policy = nullptr,
                                 const std::string* q_binary = nullptr) = 0;
  // interrupt: every RUNNING job goes back to QUEUED (restarts + 1) to be
  // resumed, or ends CANCELLED when its cancel was requested; rows that do
  // not parse end FAILED (data loss). Returns the ids re-queued. Only for
  // start-up, before any job runs, and only on a store that is not shared().
  virtual absl::StatusOr<std::vector<int64_t>> InterruptRunningJobs() = 0;
  // cancel: a QUEUED job ends CANCELLED at once, with its event. DATA_LOSS
  // (after marking it FAILED) when its row does not parse.
  virtual absl::StatusOr<pb::Job> CancelQueuedJob(int64_t id) = 0;
  // request cancel: marks a RUNNING job so that it ends CANCELLED.
  virtual absl::Status RequestCancel(int64_t id) = 0;

  // Deletes an ended job with its events; FAILED_PRECONDITION otherwise.
  virtual absl::Status DeleteJob(int64_t id) = 0;
  // The stored batches holding the events after `after_sequence`, in order,
  // at most `max_rows` (the first may begin before after_sequence + 1).
  // DATA_LOSS naming the job when a row does not decode.
  virtual absl::StatusOr<std::vector<EventBatch>> ReadEventBatches(int64_t job_id,
                                                                   int64_t after_sequence,
                                                                   int max_rows) = 0;
  // Events with sequence > after_sequence, in order, at most `limit`.
  absl::StatusOr<std::vector<pb::JobEvent>> ReadEvents(int64_t job_id, int64_t after_sequence,
                                                       int limit);
  virtual absl::StatusOr<int64_t> LastSequence(int64_t job_id) = 0;

  // --- Moving a library to another store (store_copy.h) ---
  // Rows as stored, and writes that keep a row's id, metadata, checksum and
  // event rows exactly, which the API's operations do not (they name,
  // number and checksum things themselves). For `prserver copy`, which must
  // run with no prserver on either database, so that no job moves meanwhile:
  // a SQLite file's lock refuses a running server, but nothing keeps
  // PostgreSQL replicas out (they share a database by design), so stopping
  // them is the operator's part. The same error codes as above.

  // A job's row as stored.
  struct JobRecord {
    pb::Job job;             // As stored; a row found damaged before holds its stand-in.
    std::string domain_id;   // The row's domain (a damaged row's stand-in names none).
    std::string request_id;  // Empty: submitted without one.
    std::string request_fingerprint;
    std::string damaged_data;  // The original bytes of a row found damaged; usually empty.
  };
  // NOT_FOUND; DATA_LOSS naming the job when its row does not parse (where
  // GetJob answers a FAILED stand-in).
  virtual absl::StatusOr<JobRecord> GetJobRecord(int64_t id) = 0;
  // Inserts an ended job (SUCCEEDED, FAILED or CANCELLED) under the id of
  // its name, with `events` as its event rows, one row per batch, in one
  // transaction; later submissions get larger ids. INVALID_ARGUMENT for a job
  // not ended or batches that are not consecutive; NOT_FOUND when its domain
  // does not exist; ALREADY_EXISTS when the id or the request_id is taken;
  // FAILED_PRECONDITION when this store gave the id to a job that is gone
  // (ids are never reused).
  virtual absl::Status CopyInJob(const JobRecord& record,
                                 const std::vector<EventBatch>& events) = 0;
  // Inserts a policy with its metadata as given, also under a job's id
  // ("job-{n}"). DATA_LOSS when policy.checksum() is not the checksum of
  // `q_binary`; NOT_FOUND when its domain does not exist; ALREADY_EXISTS
  // when the id is taken or reserved by a job.
  virtual absl::Status CopyInPolicy(const pb::Policy& policy, const std::string& q_binary) = 0;

 protected:
  Store() = default;
};

}  // namespace policy_reuse::server

#endif  // POLICY_REUSE_SERVER_STORE_H_
