// What both store backends do the same way, apart from SQL: how a job row
// parses (and stands in when it does not), the guards of the lifecycle's
// conditional writes, how an event row decodes, the idempotency check. One
// copy, so the backends cannot drift apart. Not part of the store contract
// (store.h): only the backends include this.
#ifndef POLICY_REUSE_SERVER_STORE_ROWS_H_
#define POLICY_REUSE_SERVER_STORE_ROWS_H_

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "absl/container/flat_hash_map.h"
#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "google/protobuf/map.h"
#include "policyreuse/v1/policy_reuse.pb.h"
#include "server/event_batch.h"
#include "server/job_lifecycle.h"

namespace policy_reuse::server::store_rows {

namespace pb = ::policyreuse::v1;

// How a row of job_event_batches holds its events.
enum EventRowFormat : int64_t {
  kOneEvent = 0,  // A serialized JobEvent (the rows of SQLite schema 2).
  kBatch = 1,     // event_batch.proto's StoredEvents.
};

// The events of a stored row; DATA_LOSS when it does not decode.
absl::StatusOr<EventBatch> DecodeEventRow(int64_t first, int64_t last, int64_t format,
                                          const std::string& bytes);

// The id of "jobs/{id}"; INTERNAL for another name.
absl::StatusOr<int64_t> JobIdFromName(const std::string& name);

// The labels as a JSON object, the form both backends filter on.
std::string LabelsJson(const google::protobuf::Map<std::string, std::string>& labels);

// `values` as a JSON array of strings: how both backends pass a list of ids
// to one SQL text (SQLite's json_each, PostgreSQL's jsonb_array_elements_text).
std::string JsonArray(const std::vector<std::string>& values);

// The rows a FindPolicies query reads (in any order), put back in the order
// of the ids asked for.
class PolicyRows {
 public:
  // `ids` must outlive this.
  explicit PolicyRows(const std::vector<std::string>& ids) : ids_(ids) {}
  explicit PolicyRows(std::vector<std::string>&& ids) = delete;
  // A row: its id and its meta bytes. DATA_LOSS when they do not parse.
  absl::Status Add(const std::string& id, const std::string& meta);
  // An entry per id asked for, empty where no row had it.
  std::vector<std::optional<pb::Policy>> InOrder() const;

 private:
  const std::vector<std::string>& ids_;
  absl::flat_hash_map<std::string, pb::Policy> rows_;
};

// The built-in office domain, created now.
pb::Domain OfficeDomain();

inline constexpr char kDataLossPrefix[] = "DATA_LOSS: ";

// The stand-in for a job row that does not parse: FAILED, saying so.
pb::Job DamagedJob(int64_t id);
// Parses a job row's data; false when it is damaged.
bool ParseJobData(int64_t id, const std::string& bytes, pb::Job* job);
// A job row's data, or the FAILED stand-in.
pb::Job ParseJobRow(int64_t id, const std::string& bytes);

// The columns of a job row a transition looks at.
struct JobRow {
  pb::JobState state = pb::JOB_STATE_UNSPECIFIED;
  std::string owner;
  int64_t generation = 0;
  bool cancel_requested = false;
  std::string data;
};

// ABORTED unless `lease` is the current run's.
absl::Status CheckLease(const JobRow& row, const JobLease& lease, const std::string& name);

// A transition's guard: the row's state must be one it starts from, and
// the new state one it leads to.
absl::Status Guard(JobTransition transition, const JobRow& row, pb::JobState to,
                   const std::string& name);

// OK when a request_id's earlier job came with the same request.
absl::Status CheckFingerprint(const pb::Job& job, const std::string& stored,
                              const std::string& request_id, const std::string& fingerprint);

// A claim's change to the job: RUNNING, and on its first run the start time
// and the RUNNING event, which it returns.
std::vector<pb::JobEvent> StartRun(pb::Job& job);

// CopyInJob's checks before it writes (store.h): the job has ended and its
// batches are consecutive and non-empty. The job's id, or INVALID_ARGUMENT.
absl::StatusOr<int64_t> CheckCopiedJob(const pb::Job& job, const std::vector<EventBatch>& events);

// CopyInPolicy's: DATA_LOSS unless the metadata's checksum is the bytes'.
absl::Status CheckCopiedPolicy(const pb::Policy& policy, const std::string& q_binary);

}  // namespace policy_reuse::server::store_rows

#endif  // POLICY_REUSE_SERVER_STORE_ROWS_H_
