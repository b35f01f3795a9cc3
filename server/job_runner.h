// Runs one claimed job of the Policy Reuse algorithm to an end, publishing
// its events live and storing them in batches.
//
// A job's events are a deterministic function of its spec (the seed
// included). Now and then (every `checkpoint_trials` trials or
// `checkpoint_interval`, whichever comes first) the runner stores a
// checkpoint — the Q table being learned, the random generator's state, the
// scores so far — in the same transaction as the events up to there. A job
// resumed after a restart goes on from its latest checkpoint, regenerating
// (and dropping) the few events stored after it, so watchers see one
// gapless sequence and the learned policy is bit for bit the one an
// uninterrupted run learns. A graceful stop checkpoints on the way out when
// a checkpoint can be taken within two trials (else the next start resumes
// from the latest one).
//
// The method (spec.method, reuse_method.h): table2 and scratch run
// RunPolicyReuse itself (Table 2, with n = 0 for scratch), which is what
// Table2Method runs too, so that they keep the checkpoints above. prq and
// bandit run through the ReuseMethod interface and take no checkpoint yet: a
// resumed prq or bandit job starts over from its first trial with its seed,
// regenerating and dropping what was stored, and so ends with the result an
// uninterrupted run has. At the end the result holds each candidate's W_i,
// trials and 95 % interval and the chosen one, and the library decision
// (library_decision.h, spec.library) decides whether the learned policy is
// stored; the decision is recorded on the job and on the policy.
//
// A similarity job (JobSpec.similarity) measures its matrix instead
// (similarity_job.h), with no checkpoint: resumed, it starts over from its
// seed, as prq does.
//
// The job's end is one transaction (job_lifecycle.h, finish): the terminal
// state change is always the job's last event, numbered after everything
// stored; `completed` is stored only together with the learned policy.
#ifndef POLICY_REUSE_SERVER_JOB_RUNNER_H_
#define POLICY_REUSE_SERVER_JOB_RUNNER_H_

#include <atomic>
#include <cstdint>

#include "absl/time/time.h"
#include "server/event_sink.h"
#include "server/job_stream.h"
#include "server/policy_table_cache.h"
#include "server/store.h"

namespace policy_reuse::server {

struct JobControl {
  std::atomic<bool> cancel{false};          // CancelJob: end as CANCELLED.
  const std::atomic<bool>* stop = nullptr;  // Server shutdown: leave RUNNING, resume later.
  // The lease could not be renewed (scheduler.h): another replica may own
  // the job by now, so the run stops at its next trial without writing.
  std::atomic<bool> lease_lost{false};
  // Set by the runner before it stores the job's end: from then on the job
  // no longer takes a place in the queue, so a client that has seen it end
  // can submit at once into a full queue (the worker still holds the job
  // until the store's write returns).
  std::atomic<bool> ending{false};
};

struct RunnerOptions {
  // A checkpoint at most this many trials, or this long, after the last.
  int checkpoint_trials = 20000;
  absl::Duration checkpoint_interval = absl::Seconds(10);
  EventSinkOptions events;
  // Decoded candidate tables kept between jobs (policy_table_cache.h).
  int64_t policy_cache_bytes = kDefaultPolicyCacheBytes;
};

// Greedy trials run on a finished policy to measure its gain.
inline constexpr int kPolicyTestTrials = 1000;

// Runs `claimed` (just claimed from the store) until it ends, the server
// stops, or its lease is lost (a stale run writes nothing and stops). On a
// shared store (replicas), a store call that answers UNAVAILABLE (the
// database out of reach for its whole retry window) stops the run too,
// without ending the job, which a replica resumes once the lease expired;
// on one server's SQLite file it ends the job FAILED. A run that stops
// without ending the job leaves the job's stream in `streams` for its
// watchers: the job goes on after a restart or on another replica. The
// job's policies are read through `tables`.
void RunJob(Store& store, StreamRegistry& streams, PolicyTableCache& tables,
            Store::ClaimedJob claimed, JobControl& control, const RunnerOptions& options);

}  // namespace policy_reuse::server

#endif  // POLICY_REUSE_SERVER_JOB_RUNNER_H_
