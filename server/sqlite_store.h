// The SQLite backend of the store contract (store.h): the whole state in
// one file.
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
// Schema: PRAGMA user_version, migrated up to kSchemaVersion at Open.
#ifndef POLICY_REUSE_SERVER_SQLITE_STORE_H_
#define POLICY_REUSE_SERVER_SQLITE_STORE_H_

#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "absl/base/thread_annotations.h"
#include "absl/synchronization/mutex.h"
#include "server/sqlite.h"
#include "server/store.h"
#include "server/wal_checkpointer.h"

namespace policy_reuse::server {

class SqliteStore final : public Store {
 public:
  static constexpr int kSchemaVersion = 3;

  // Store::Open for a SQLite path.
  static absl::StatusOr<std::unique_ptr<Store>> Open(const std::string& path,
                                                     const StoreOptions& options = {});
  ~SqliteStore() override;

  using Store::FinishJob;
  using Store::RecordProgress;

  bool shared() const override { return false; }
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
  SqliteStore(std::string path, StoreOptions options, int lock_fd,
              std::unique_ptr<Connection> writer)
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
  // Checkpoints the log off the writer's thread; destroyed after writer_,
  // whose commits call it.
  std::unique_ptr<WalCheckpointer> checkpointer_;
};

}  // namespace policy_reuse::server

#endif  // POLICY_REUSE_SERVER_SQLITE_STORE_H_
