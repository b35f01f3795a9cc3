#include "server/store_rows.h"

#include <utility>

#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "common/office.h"
#include "common/policy_codec.h"
#include "nlohmann/json.hpp"
#include "server/events.h"
#include "server/names.h"

namespace policy_reuse::server::store_rows {

absl::StatusOr<EventBatch> DecodeEventRow(int64_t first, int64_t last, int64_t format,
                                          const std::string& bytes) {
  if (format == kBatch) return EventBatch::Decode(first, last, bytes);
  pb::JobEvent event;
  if (format != kOneEvent || first != last || !event.ParseFromString(bytes)) {
    return absl::DataLossError(absl::StrCat("stored event ", first, " does not parse"));
  }
  EventBatch batch(first);
  batch.Append(std::move(event));
  return batch;
}

absl::StatusOr<int64_t> JobIdFromName(const std::string& name) {
  int64_t id = 0;
  if (!absl::SimpleAtoi(absl::string_view(name).substr(5), &id)) {
    return absl::InternalError(absl::StrCat("bad job name ", name));
  }
  return id;
}

std::string JsonArray(const std::vector<std::string>& values) {
  // Never throws: bytes that are not UTF-8 (no stored id has them) become
  // U+FFFD, which matches no id either.
  return nlohmann::json(values).dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
}

absl::Status PolicyRows::Add(const std::string& id, const std::string& meta) {
  pb::Policy policy;
  if (!policy.ParseFromString(meta)) {
    return absl::DataLossError(absl::StrCat("stored policy policies/", id, " does not parse"));
  }
  rows_[id] = std::move(policy);
  return absl::OkStatus();
}

std::vector<std::optional<pb::Policy>> PolicyRows::InOrder() const {
  std::vector<std::optional<pb::Policy>> in_order;
  in_order.reserve(ids_.size());
  for (const std::string& id : ids_) {
    const auto it = rows_.find(id);
    in_order.push_back(it == rows_.end() ? std::nullopt : std::make_optional(it->second));
  }
  return in_order;
}

std::string LabelsJson(const google::protobuf::Map<std::string, std::string>& labels) {
  nlohmann::json j = nlohmann::json::object();
  for (const auto& [k, v] : labels) j[k] = v;
  return j.dump();
}

pb::Domain OfficeDomain() {
  pb::Domain office;
  office.set_name("domains/office");
  office.set_map_text(std::string(OfficeMapText()));
  office.set_width(OfficeMap().width());
  office.set_height(OfficeMap().height());
  office.set_num_states(OfficeMap().num_cells());
  office.set_builtin(true);
  *office.mutable_create_time() = Now();
  return office;
}

pb::Job DamagedJob(int64_t id) {
  pb::Job job;
  job.set_name(JobName(id));
  job.set_state(pb::JOB_STATE_FAILED);
  *job.mutable_error() = ErrorProto(absl::DataLossError("the stored job does not parse"));
  return job;
}

bool ParseJobData(int64_t id, const std::string& bytes, pb::Job* job) {
  if (!job->ParseFromString(bytes) || job->name() != JobName(id)) return false;
  UpgradeLegacyJobError(job);
  return true;
}

pb::Job ParseJobRow(int64_t id, const std::string& bytes) {
  pb::Job job;
  if (!ParseJobData(id, bytes, &job)) return DamagedJob(id);
  return job;
}

absl::Status CheckLease(const JobRow& row, const JobLease& lease, const std::string& name) {
  if (row.owner == lease.owner && row.generation == lease.generation) return absl::OkStatus();
  return absl::AbortedError(absl::StrCat(name, " is no longer owned by this run (owner ",
                                         lease.owner, " generation ", lease.generation, ", now ",
                                         row.owner, " generation ", row.generation, ")"));
}

absl::Status Guard(JobTransition transition, const JobRow& row, pb::JobState to,
                   const std::string& name) {
  return CheckTransition(transition, row.state, to, name);
}

absl::Status CheckFingerprint(const pb::Job& job, const std::string& stored,
                              const std::string& request_id, const std::string& fingerprint) {
  // Jobs from before fingerprints (SQLite schema 1) take any retry.
  if (stored == fingerprint || stored.empty()) return absl::OkStatus();
  return absl::InvalidArgumentError(
      absl::StrCat("request_id '", request_id.substr(0, 64), "' was already used by ", job.name(),
                   " for a different request; use a new request_id for a new job"));
}

std::vector<pb::JobEvent> StartRun(pb::Job& job) {
  const bool first_run = !job.has_start_time();
  job.set_state(pb::JOB_STATE_RUNNING);
  std::vector<pb::JobEvent> events;
  if (first_run) {
    *job.mutable_start_time() = Now();
    pb::JobEvent running = StateEvent(pb::JOB_STATE_RUNNING, "");
    running.set_job(job.name());
    running.set_sequence(job.last_sequence() + 1);
    job.set_last_sequence(running.sequence());
    events.push_back(std::move(running));
  }
  return events;
}

absl::StatusOr<int64_t> CheckCopiedJob(const pb::Job& job, const std::vector<EventBatch>& events) {
  auto id = JobIdFromName(job.name());
  if (!id.ok()) return absl::InvalidArgumentError(id.status().message());
  if (!IsTerminal(job.state())) {
    return absl::InvalidArgumentError(absl::StrCat(
        job.name(), " is ", pb::JobState_Name(job.state()), "; only ended jobs are copied"));
  }
  int64_t next = 0;
  for (const EventBatch& batch : events) {
    if (batch.empty() || (next != 0 && batch.first_sequence() != next)) {
      return absl::InvalidArgumentError(absl::StrCat(
          job.name(), ": the event rows are not consecutive (a row of ", batch.first_sequence(),
          "..", batch.last_sequence(), " after ", next - 1, ")"));
    }
    next = batch.last_sequence() + 1;
  }
  return *id;
}

absl::Status CheckCopiedPolicy(const pb::Policy& policy, const std::string& q_binary) {
  if (const uint32_t actual = QTableChecksum(q_binary); policy.checksum() != actual) {
    return absl::DataLossError(absl::StrCat("the Q table of ", policy.name(), " has checksum ",
                                            actual, " but its metadata says ", policy.checksum()));
  }
  return absl::OkStatus();
}

}  // namespace policy_reuse::server::store_rows
