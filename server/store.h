// The persistent state of the service in one SQLite file: domains, the
// policy library, jobs (the queue included) and every job event.
//
// Concurrency: one writer connection behind a mutex, every write one short
// `BEGIN IMMEDIATE` transaction; reads on a pool of their own connections.
// With WAL, readers never wait for the writer and the busy timeout absorbs
// checkpoints, so `database is locked` never reaches a client. A write that
// changes several rows (a job ending with its event and its learned policy)
// is one transaction, so a crash never leaves half of it.
//
// One process at a time: Open takes an exclusive lock (flock) on the
// database file for the store's life, released by the kernel if the process
// dies, so a second prserver on the same file refuses to start instead of
// running its jobs too. "<path>.lock" holds the owner's pid, for messages.
//
// Jobs change state only through the transitions of job_lifecycle.h, each a
// conditional write: ABORTED when a lease no longer matches (the caller's
// run is stale), FAILED_PRECONDITION when the job is not in a state the
// transition starts from.
#ifndef POLICY_REUSE_SERVER_STORE_H_
#define POLICY_REUSE_SERVER_STORE_H_

#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "absl/base/thread_annotations.h"
#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/synchronization/mutex.h"
#include "policyreuse/v1/policy_reuse.pb.h"
#include "server/event_batch.h"
#include "server/job_lifecycle.h"
#include "server/sqlite.h"

namespace policy_reuse::server {

namespace pb = ::policyreuse::v1;

inline constexpr int kSchemaVersion = 3;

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

struct StoreOptions {
  SqliteOptions sqlite;
  // Most reader connections open at once; a read beyond them waits for one
  // to be returned (each holds file descriptors and a page cache).
  int max_readers = 8;
};

// A canonical text form of a goal set, order-insensitive: "x,y;x,y" sorted.
std::string GoalsKey(const pb::Task& task);

class Store {
 public:
  ~Store();
  Store(const Store&) = delete;
  Store& operator=(const Store&) = delete;

  // Opens or creates the database, applies migrations up to kSchemaVersion,
  // and makes sure the built-in office domain exists. FAILED_PRECONDITION
  // when another process has the database open.
  static absl::StatusOr<std::unique_ptr<Store>> Open(const std::string& path,
                                                     const StoreOptions& options = {});

  // --- Domains ---
  absl::Status CreateDomain(const pb::Domain& domain);  // name = domains/{id}
  absl::StatusOr<pb::Domain> GetDomain(const std::string& id);
  absl::StatusOr<Page<pb::Domain>> ListDomains(int page_size, const std::string& after);
  absl::Status DeleteDomain(const std::string& id);

  // --- Policies ---
  // `policy` holds BASIC metadata; `q_binary` the PRQT encoding. Ids that
  // start with kJobPolicyPrefix are INVALID_ARGUMENT; ids reserved by a job
  // ALREADY_EXISTS.
  absl::Status InsertPolicy(const pb::Policy& policy, const std::string& q_binary);
  absl::StatusOr<pb::Policy> GetPolicy(const std::string& id);
  // The PRQT bytes, checked against the stored checksum (QTableChecksum).
  absl::StatusOr<std::string> GetPolicyTable(const std::string& id);
  absl::StatusOr<Page<pb::Policy>> ListPolicies(const PolicyFilter& filter, int page_size,
                                                const std::string& after);
  // FAILED_PRECONDITION while a QUEUED or RUNNING job has it as a candidate.
  absl::Status DeletePolicy(const std::string& id);
  // Ids of every policy of a domain, in id order.
  absl::StatusOr<std::vector<std::string>> PolicyIdsOfDomain(const std::string& domain_id);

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
  absl::StatusOr<pb::Job> InsertJob(NewJob job, bool* existed);
  // The job submitted with `request_id`, checked against the fingerprint as
  // InsertJob does; NOT_FOUND when none was.
  absl::StatusOr<pb::Job> FindJobByRequestId(const std::string& request_id,
                                             const std::string& request_fingerprint);

  // A job row that does not parse reads as a FAILED job whose error starts
  // with "DATA_LOSS", so one corrupt row never fails a page.
  absl::StatusOr<pb::Job> GetJob(int64_t id);
  absl::StatusOr<Page<pb::Job>> ListJobs(pb::JobState state, int page_size,
                                         const std::string& after);
  absl::StatusOr<std::vector<int64_t>> JobIdsInState(pb::JobState state);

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
  absl::StatusOr<ClaimedJob> ClaimJob(int64_t id, const std::string& owner);
  // progress: replaces the row with `job`, appends `events` and, when given,
  // replaces the checkpoint (covering events up to `checkpoint_sequence`),
  // atomically. Returns whether a cancel was requested.
  absl::StatusOr<bool> RecordProgress(const pb::Job& job, const JobLease& lease,
                                      const std::vector<pb::JobEvent>& events,
                                      const std::string* checkpoint = nullptr,
                                      int64_t checkpoint_sequence = 0);
  absl::StatusOr<bool> RecordProgress(const pb::Job& job, const JobLease& lease,
                                      const EventBatch& events,
                                      const std::string* checkpoint = nullptr,
                                      int64_t checkpoint_sequence = 0);
  // finish: `job` in its terminal state with its last events and, on
  // success, its learned policy (under the reserved id), atomically; the
  // checkpoint goes, and the policy id's reservation ends (the policy, if
  // any, now holds the id). CANCELLED, writing nothing, when `job` is not
  // CANCELLED but a cancel was requested: the caller finishes it CANCELLED
  // instead.
  absl::Status FinishJob(const pb::Job& job, const JobLease& lease,
                         const std::vector<pb::JobEvent>& events,
                         const pb::Policy* policy = nullptr, const std::string* q_binary = nullptr);
  absl::Status FinishJob(const pb::Job& job, const JobLease& lease, const EventBatch& events,
                         const pb::Policy* policy = nullptr, const std::string* q_binary = nullptr);
  // interrupt: every RUNNING job goes back to QUEUED (restarts + 1) to be
  // resumed, or ends CANCELLED when its cancel was requested; rows that do
  // not parse end FAILED (data loss). Returns the ids re-queued. Only for
  // start-up, before any job runs.
  absl::StatusOr<std::vector<int64_t>> InterruptRunningJobs();
  // cancel: a QUEUED job ends CANCELLED at once, with its event. DATA_LOSS
  // (after marking it FAILED) when its row does not parse.
  absl::StatusOr<pb::Job> CancelQueuedJob(int64_t id);
  // request cancel: marks a RUNNING job so that it ends CANCELLED.
  absl::Status RequestCancel(int64_t id);

  // Deletes an ended job with its events; FAILED_PRECONDITION otherwise.
  absl::Status DeleteJob(int64_t id);
  // The stored batches holding the events after `after_sequence`, in order,
  // at most `max_rows` (the first may begin before after_sequence + 1).
  // DATA_LOSS naming the job when a row does not decode.
  absl::StatusOr<std::vector<EventBatch>> ReadEventBatches(int64_t job_id, int64_t after_sequence,
                                                           int max_rows);
  // Events with sequence > after_sequence, in order, at most `limit`.
  absl::StatusOr<std::vector<pb::JobEvent>> ReadEvents(int64_t job_id, int64_t after_sequence,
                                                       int limit);
  absl::StatusOr<int64_t> LastSequence(int64_t job_id);

 private:
  Store(std::string path, StoreOptions options, int lock_fd, std::unique_ptr<Connection> writer)
      : path_(std::move(path)), options_(options), lock_fd_(lock_fd), writer_(std::move(writer)) {}
  absl::Status Migrate() ABSL_EXCLUSIVE_LOCKS_REQUIRED(write_mu_);
  absl::Status EnsureOfficeDomain();

  // Runs `body` inside BEGIN IMMEDIATE ... COMMIT on the writer connection,
  // rolling back when it fails.
  absl::Status Write(const std::function<absl::Status(Connection&)>& body);
  // Runs `body` on a pooled reader connection.
  absl::Status Read(const std::function<absl::Status(Connection&)>& body);

  const std::string path_;
  const StoreOptions options_;
  const int lock_fd_;  // Holds the flock on the database file; closed (unlocked) last.
  absl::Mutex write_mu_;
  std::unique_ptr<Connection> writer_ ABSL_GUARDED_BY(write_mu_);
  absl::Mutex read_mu_;
  std::vector<std::unique_ptr<Connection>> readers_ ABSL_GUARDED_BY(read_mu_);
  int open_readers_ ABSL_GUARDED_BY(read_mu_) = 0;  // Idle in readers_ or in use.
};

}  // namespace policy_reuse::server

#endif  // POLICY_REUSE_SERVER_STORE_H_
