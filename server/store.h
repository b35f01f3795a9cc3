// The persistent state of the service in one SQLite file: domains, the
// policy library, jobs (the queue included) and every job event.
//
// Concurrency: one writer connection behind a mutex, every write one short
// `BEGIN IMMEDIATE` transaction; reads on a pool of their own connections.
// With WAL, readers never wait for the writer and the busy timeout absorbs
// checkpoints, so `database is locked` never reaches a client. A write that
// changes several rows (a job ending with its event and its learned policy)
// is one transaction, so a crash never leaves half of it.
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
#include "server/sqlite.h"

namespace policy_reuse::server {

namespace pb = ::policyreuse::v1;

inline constexpr int kSchemaVersion = 1;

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
  // Opens or creates the database, applies migrations up to kSchemaVersion,
  // and makes sure the built-in office domain exists.
  static absl::StatusOr<std::unique_ptr<Store>> Open(const std::string& path,
                                                     const StoreOptions& options = {});

  // --- Domains ---
  absl::Status CreateDomain(const pb::Domain& domain);  // name = domains/{id}
  absl::StatusOr<pb::Domain> GetDomain(const std::string& id);
  absl::StatusOr<Page<pb::Domain>> ListDomains(int page_size, const std::string& after);
  absl::Status DeleteDomain(const std::string& id);

  // --- Policies ---
  // `policy` holds BASIC metadata; `q_binary` the PRQT encoding.
  absl::Status InsertPolicy(const pb::Policy& policy, const std::string& q_binary);
  absl::StatusOr<pb::Policy> GetPolicy(const std::string& id);
  // The PRQT bytes, checked against the stored checksum.
  absl::StatusOr<std::string> GetPolicyTable(const std::string& id);
  absl::StatusOr<Page<pb::Policy>> ListPolicies(const PolicyFilter& filter, int page_size,
                                                const std::string& after);
  absl::Status DeletePolicy(const std::string& id);
  // Ids of every policy of a domain, in id order.
  absl::StatusOr<std::vector<std::string>> PolicyIdsOfDomain(const std::string& domain_id);

  // --- Jobs ---
  // Inserts a job (name and sequence filled in by the store) with its first
  // event. With a non-empty request_id already used, returns that job's id
  // and `*existed` = true instead.
  absl::StatusOr<int64_t> InsertJob(pb::Job job, const pb::JobEvent& first_event,
                                    const std::string& request_id, bool* existed);
  absl::StatusOr<pb::Job> GetJob(int64_t id);
  absl::StatusOr<Page<pb::Job>> ListJobs(pb::JobState state, int page_size,
                                         const std::string& after);
  absl::StatusOr<std::vector<int64_t>> JobIdsInState(pb::JobState state);
  // Replaces the job row and appends `events`, atomically. When `policy` is
  // set it is added to the library in the same transaction.
  absl::Status UpdateJob(const pb::Job& job, const std::vector<pb::JobEvent>& events,
                         const pb::Policy* policy = nullptr, const std::string* q_binary = nullptr);
  // Deletes an ended job with its events; FAILED_PRECONDITION otherwise.
  absl::Status DeleteJob(int64_t id);
  // Events with sequence > after_sequence, in order, at most `limit`.
  absl::StatusOr<std::vector<pb::JobEvent>> ReadEvents(int64_t job_id, int64_t after_sequence,
                                                       int limit);
  absl::StatusOr<int64_t> LastSequence(int64_t job_id);

 private:
  explicit Store(std::string path, StoreOptions options, std::unique_ptr<Connection> writer)
      : path_(std::move(path)), options_(options), writer_(std::move(writer)) {}
  absl::Status Migrate() ABSL_EXCLUSIVE_LOCKS_REQUIRED(write_mu_);
  absl::Status EnsureOfficeDomain();

  // Runs `body` inside BEGIN IMMEDIATE ... COMMIT on the writer connection,
  // rolling back when it fails.
  absl::Status Write(const std::function<absl::Status(Connection&)>& body);
  // Runs `body` on a pooled reader connection.
  absl::Status Read(const std::function<absl::Status(Connection&)>& body);

  const std::string path_;
  const StoreOptions options_;
  absl::Mutex write_mu_;
  std::unique_ptr<Connection> writer_ ABSL_GUARDED_BY(write_mu_);
  absl::Mutex read_mu_;
  std::vector<std::unique_ptr<Connection>> readers_ ABSL_GUARDED_BY(read_mu_);
  int open_readers_ ABSL_GUARDED_BY(read_mu_) = 0;  // Idle in readers_ or in use.
};

}  // namespace policy_reuse::server

#endif  // POLICY_REUSE_SERVER_STORE_H_
