// Helpers shared by the in-process tests of the store (server/store.h), on
// SQLite files and PostgreSQL databases alike.
#ifndef POLICY_REUSE_TESTS_SERVICE_STORE_TEST_UTIL_H_
#define POLICY_REUSE_TESTS_SERVICE_STORE_TEST_UTIL_H_

#include <cstdint>

#include "policyreuse/v1/policy_reuse.pb.h"
#include "server/store.h"

namespace policy_reuse::testing {

// A job as the scheduler hands it to Store::InsertJob: QUEUED on the office
// domain, its first event "submitted" with sequence 1; it learns no policy
// unless `skip_library` is false.
server::Store::NewJob QueuedJob(bool skip_library = true);

// Inserts `job` into `store`, expecting OK; returns the job's id (0 when the
// insert failed).
int64_t InsertJob(server::Store& store, server::Store::NewJob job = QueuedJob());

// A RUNNING state event with `sequence`: a stand-in for a run's progress.
policyreuse::v1::JobEvent ProgressEvent(int64_t sequence);

}  // namespace policy_reuse::testing

#endif  // POLICY_REUSE_TESTS_SERVICE_STORE_TEST_UTIL_H_
