#include "server/similarity_job.h"

#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/time/clock.h"
#include "common/policy_codec.h"
#include "common/similarity_matrix.h"
#include "server/names.h"
#include "server/similarity_spec.h"
#include "server/stored_inputs.h"
#include "server/validation.h"

namespace policy_reuse::server {
namespace {

SimilarityRunEnd Failed(absl::Status s) { return {SimilarityRunEnd::kFailed, std::move(s)}; }

// The domain's map and every policy's table and task, in spec order.
struct SimilarityInputs {
  GridMap map;
  std::vector<std::shared_ptr<const QTable>> tables;
  std::vector<Task> tasks;
  std::vector<pb::Task> task_protos;
};

absl::StatusOr<SimilarityInputs> LoadInputs(Store& store, PolicyTableCache& tables,
                                            const pb::JobSpec& spec) {
  auto map = LoadDomainMap(store, spec);
  if (!map.ok()) return map.status();
  SimilarityInputs inputs{*std::move(map), {}, {}, {}};
  auto policies = LoadPolicies(store, tables, spec.candidate_policies(), "policy");
  if (!policies.ok()) return policies.status();
  for (int i = 0; i < spec.candidate_policies_size(); ++i) {
    StoredPolicy& policy = (*policies)[i];
    auto task = TaskFromProto(spec.candidate_policies(i), policy.meta.task(), inputs.map);
    if (!task.ok()) return task.status();
    inputs.tables.push_back(std::move(policy.table));
    inputs.tasks.push_back(*std::move(task));
    inputs.task_protos.push_back(policy.meta.task());
  }
  return inputs;
}

}  // namespace

SimilarityRunEnd MeasureSimilarity(Store& store, PolicyTableCache& tables, pb::Job& job,
                                   EventSink& sink, const JobControl& control) {
  const pb::JobSpec& spec = job.spec();
  auto inputs = LoadInputs(store, tables, spec);
  if (!inputs.ok()) return Failed(inputs.status());
  std::vector<const QTable*> policies;
  for (const auto& q : inputs->tables) policies.push_back(q.get());
  const SimilarityMatrixConfig config = SimilarityConfigOf(spec);
  auto run = SimilarityMatrixRun::Create(inputs->map, inputs->tasks, policies, config);
  if (!run.ok()) return Failed(run.status());

  const int n = run->num_policies();
  const int entries = run->num_entries();
  const int trials_per_entry = config.runs * config.trials;
  // Into the result only when complete: a running job's GetJob shows no
  // half-measured matrix (its entries so far are its events).
  job.clear_result();
  pb::SimilarityMatrix matrix;
  pb::SimilarityMatrix* m = &matrix;
  *m->mutable_policies() = spec.candidate_policies();
  for (const pb::Task& t : inputs->task_protos) *m->add_tasks() = t;
  m->set_trials(config.trials);
  m->set_runs(config.runs);
  m->mutable_mean()->Resize(entries, 0.0);
  m->mutable_stddev()->Resize(entries, 0.0);
  pb::JobProgress* progress = job.mutable_progress();
  progress->set_trials_total(static_cast<int32_t>(SimilarityTrials(spec)));

  bool cancel_requested = false;
  for (int k = 0; k < entries; ++k) {
    if (control.cancel.load() || cancel_requested) return {SimilarityRunEnd::kCancelled, {}};
    if (control.lease_lost.load()) {
      // Another replica may own the job by now: write nothing more.
      return Failed(absl::AbortedError(
          absl::StrCat(job.name(), ": its lease could not be renewed; nothing more is written")));
    }
    if (control.stop != nullptr && control.stop->load()) {
      if (absl::Status s = sink.Flush(&cancel_requested); !s.ok()) return Failed(s);
      return {SimilarityRunEnd::kStopped, {}};
    }
    const SimilarityCell cell = run->Entry(k);
    m->set_mean(k, cell.mean);
    m->set_stddev(k, cell.stddev);
    pb::JobEvent e;
    pb::SimilarityEntry* entry = e.mutable_similarity_entry();
    entry->set_row(k / n);
    entry->set_column(k % n);
    entry->set_policy(spec.candidate_policies(k / n));
    entry->set_task_policy(spec.candidate_policies(k % n));
    entry->set_mean(cell.mean);
    entry->set_stddev(cell.stddev);
    entry->set_entries_done(k + 1);
    entry->set_entries_total(entries);
    sink.Emit(std::move(e));
    // Never backwards, also while a resumed run catches up.
    const int done = (k + 1) * trials_per_entry;
    if (done > progress->trials_done()) progress->set_trials_done(done);
    if (sink.FlushDue(absl::Now())) {
      if (absl::Status s = sink.Flush(&cancel_requested); !s.ok()) return Failed(s);
    }
  }
  if (control.cancel.load() || cancel_requested) return {SimilarityRunEnd::kCancelled, {}};
  *job.mutable_result()->mutable_similarity_matrix() = std::move(matrix);
  return {SimilarityRunEnd::kSucceeded, {}};
}

}  // namespace policy_reuse::server
