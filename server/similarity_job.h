// Measures the matrix of a claimed similarity job (JobSpec.similarity,
// similarity_spec.h) into its result, streaming one SimilarityEntry event
// per entry, in row-major order, and the job's progress (runs * trials
// trials per entry).
//
// Restart: no checkpoint. Every entry is a function of the spec and the
// seed alone (common/similarity_matrix.h), so a job resumed after a restart
// measures again from entry 0; the sink drops the entry events it had
// stored (they come out the same), watchers see one gapless sequence, and
// the matrix is bit for bit that of an uninterrupted run. An entry costs
// runs * trials trials (1000 by default, milliseconds), so little is redone.
// Cancellation, a server stop and a lost lease are checked between entries.
//
// Thread safety: runs on the job's thread, on one core; `store`, `tables`
// (which the policies are read through), `job` and `sink` are borrowed for
// the call.
#ifndef POLICY_REUSE_SERVER_SIMILARITY_JOB_H_
#define POLICY_REUSE_SERVER_SIMILARITY_JOB_H_

#include "absl/status/status.h"
#include "policyreuse/v1/policy_reuse.pb.h"
#include "server/event_sink.h"
#include "server/job_runner.h"
#include "server/policy_table_cache.h"
#include "server/store.h"

namespace policy_reuse::server {

struct SimilarityRunEnd {
  enum Kind {
    kSucceeded,  // job.result().similarity_matrix() holds the matrix.
    kFailed,     // `error` says why (ABORTED: the lease went stale).
    kCancelled,  // CancelJob.
    kStopped,    // The server stops: what was emitted is stored; resume later.
  };
  Kind kind = kFailed;
  absl::Status error;
};

SimilarityRunEnd MeasureSimilarity(Store& store, PolicyTableCache& tables, pb::Job& job,
                                   EventSink& sink, const JobControl& control);

}  // namespace policy_reuse::server

#endif  // POLICY_REUSE_SERVER_SIMILARITY_JOB_H_
