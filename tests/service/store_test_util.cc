#include "tests/service/store_test_util.h"

#include <string>
#include <utility>

#include "gtest/gtest.h"
#include "server/events.h"

namespace policy_reuse::testing {

namespace pb = ::policyreuse::v1;

server::Store::NewJob QueuedJob(bool skip_library) {
  server::Store::NewJob job;
  job.job.set_state(pb::JOB_STATE_QUEUED);
  job.job.mutable_spec()->set_domain("domains/office");
  job.job.mutable_spec()->set_skip_library(skip_library);
  job.first_event = server::StateEvent(pb::JOB_STATE_QUEUED, "submitted");
  job.first_event.set_sequence(1);
  return job;
}

int64_t InsertJob(server::Store& store, server::Store::NewJob job) {
  bool existed = false;
  auto inserted = store.InsertJob(std::move(job), &existed);
  EXPECT_TRUE(inserted.ok()) << inserted.status();
  return inserted.ok() ? std::stoll(inserted->name().substr(5)) : 0;
}

pb::JobEvent ProgressEvent(int64_t sequence) {
  pb::JobEvent e = server::StateEvent(pb::JOB_STATE_RUNNING, "progress");
  e.set_sequence(sequence);
  return e;
}

}  // namespace policy_reuse::testing
