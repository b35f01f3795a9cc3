#include "server/store.h"

#include <algorithm>
#include <utility>

#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "server/names.h"
#include "server/postgres_store.h"
#include "server/sqlite_store.h"

namespace policy_reuse::server {

std::string GoalsKey(const pb::Task& task) {
  std::vector<std::pair<int, int>> goals;
  for (const pb::Cell& c : task.goals()) goals.emplace_back(c.x(), c.y());
  std::sort(goals.begin(), goals.end());
  return absl::StrJoin(goals, ";", [](std::string* out, const std::pair<int, int>& g) {
    absl::StrAppend(out, g.first, ",", g.second);
  });
}

std::string DefaultPolicyId(int64_t job_id) { return absl::StrCat(kJobPolicyPrefix, job_id); }

bool IsPostgresUri(const std::string& db) {
  return absl::StartsWith(db, "postgresql://") || absl::StartsWith(db, "postgres://");
}

absl::StatusOr<std::unique_ptr<Store>> Store::Open(const std::string& db,
                                                   const StoreOptions& options) {
  if (IsPostgresUri(db)) return OpenPostgresStore(db, options);
  return SqliteStore::Open(db, options);
}

absl::StatusOr<bool> Store::RecordProgress(const pb::Job& job, const JobLease& lease,
                                           const std::vector<pb::JobEvent>& events,
                                           const std::string* checkpoint,
                                           int64_t checkpoint_sequence) {
  auto batch = EventBatch::Of(events);
  if (!batch.ok()) return absl::InvalidArgumentError(batch.status().message());
  return RecordProgress(job, lease, *batch, checkpoint, checkpoint_sequence);
}

absl::Status Store::FinishJob(const pb::Job& job, const JobLease& lease,
                              const std::vector<pb::JobEvent>& events, const pb::Policy* policy,
                              const std::string* q_binary) {
  auto batch = EventBatch::Of(events);
  if (!batch.ok()) return absl::InvalidArgumentError(batch.status().message());
  return FinishJob(job, lease, *batch, policy, q_binary);
}

absl::StatusOr<std::vector<pb::JobEvent>> Store::ReadEvents(int64_t job_id, int64_t after_sequence,
                                                            int limit) {
  std::vector<pb::JobEvent> events;
  const std::string name = JobName(job_id);
  while (static_cast<int>(events.size()) < limit) {
    const int64_t after = events.empty() ? after_sequence : events.back().sequence();
    auto batches = ReadEventBatches(job_id, after, 16);
    if (!batches.ok()) return batches.status();
    if (batches->empty()) break;
    for (const EventBatch& b : *batches) {
      b.ForEachAfter(name, after, [&](const pb::JobEvent& e) {
        if (static_cast<int>(events.size()) < limit) events.push_back(e);
      });
    }
  }
  return events;
}

}  // namespace policy_reuse::server
