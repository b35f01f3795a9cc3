// Moving a library from one store to another (`prserver copy`, e.g. from
// the SQLite file of one machine to the PostgreSQL database of a team),
// through the store contract only (store.h), so any backend to any backend.
//
// What moves: every domain that is not built in, every policy with its
// metadata and Q table bytes exactly (checksums verified on read and after
// the write), and every ended job (SUCCEEDED, FAILED or CANCELLED) under its
// own id, with its request_id and its events as stored: the same rows, so
// watching it on the destination replays the same stream (a row of SQLite
// schema 2, one event in the older form, is written in the batch form). Ids are kept
// (jobs/{n}, policies/job-{n}); the destination's next job gets a larger id.
//
// Queued and running jobs do not move: a copy moves a library at rest. They
// make the copy fail, naming them (let them end on the source, or cancel
// them), unless CopyOptions.skip_active_jobs leaves them behind. Running
// them on the destination would need their checkpoints and reservations
// moved too, and a source that could still run them would run them twice.
//
// Two passes. The first reads everything (both stores) and decides each
// item: copy it, skip it as identical (merge), or a problem: a damaged
// source row (a Q table failing its checksum, a job or an event row that
// does not parse), an item that differs in the destination, an active job.
// Any problem fails the copy before anything is written, every problem
// named. The second pass copies, reading each item again and reading it back
// from the destination after the write. A failure there (the destination's
// disk full, a lost connection) leaves what was copied before it; a second
// run with `merge` goes on from there, as the copied items are identical.
//
// Consistency: no prserver may run on either database during the copy. On
// SQLite, Store::Open enforces it (the file's flock); on PostgreSQL, where
// replicas share a database, it cannot, so `prserver copy` first looks for
// their sessions (OtherPrserversOnDatabase, postgres_store.h) and refuses
// unless --force.
//
// Thread safety: one call at a time per pair of stores.
#ifndef POLICY_REUSE_SERVER_STORE_COPY_H_
#define POLICY_REUSE_SERVER_STORE_COPY_H_

#include <cstdint>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "server/store.h"

namespace policy_reuse::server {

struct CopyOptions {
  // Without it, a destination holding anything (a domain other than the
  // built-in one, a policy or a job) is refused. With it, an item whose id
  // the destination already holds is skipped when it is identical and fails
  // the copy when it differs.
  bool merge = false;
  // Leave queued and running jobs behind, listed in the report, instead of
  // failing.
  bool skip_active_jobs = false;
  // Leave damaged source rows behind, listed in the report, instead of
  // failing. A job's learned policy left behind leaves the job without it.
  bool skip_damaged = false;
};

struct CopyReport {
  struct Count {
    int copied = 0;
    int identical = 0;  // Already in the destination (merge).
  };
  Count domains;
  Count policies;
  Count jobs;
  int64_t event_rows = 0;  // Copied.
  // What was not copied and why ("jobs/3 is JOB_STATE_QUEUED", "policies/x:
  // ... fails its checksum"), with skip_active_jobs or skip_damaged.
  std::vector<std::string> left_behind;
};

// Copies `from` into `to` (see above). FAILED_PRECONDITION for a destination
// that is not empty (without merge), items that differ in it, and active
// jobs; DATA_LOSS for damaged rows in the source, or a row that does not
// read back as written; either names every item concerned (up to 20). Errors
// of either store pass through, saying which item was being copied.
absl::StatusOr<CopyReport> CopyStore(Store& from, Store& to, const CopyOptions& options = {});

}  // namespace policy_reuse::server

#endif  // POLICY_REUSE_SERVER_STORE_COPY_H_
