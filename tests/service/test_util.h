// Helpers shared by the service integration tests: a fixture with a running
// server, and short forms of the calls the tests make again and again.
#ifndef POLICY_REUSE_TESTS_SERVICE_TEST_UTIL_H_
#define POLICY_REUSE_TESTS_SERVICE_TEST_UTIL_H_

#include <memory>
#include <string>
#include <vector>

#include "common/q_table.h"
#include "gtest/gtest.h"
#include "policyreuse/v1/policy_reuse.grpc.pb.h"
#include "tests/service/server_process.h"

namespace policy_reuse::testing {

namespace pb = ::policyreuse::v1;

pb::Task TaskAt(int x, int y);

// A spec on the office domain with goal (x, y) and a fixed seed.
pb::JobSpec OfficeSpec(int x, int y, uint64_t seed = 7);

// A from-scratch spec that takes minutes by construction, so that a test
// finds it running: a million trials of up to 1000 steps each (gamma 0
// keeps every gain 0, so nothing converges early), not kept in the library.
pb::JobSpec SlowOfficeSpec(int x = 12, int y = 15, uint64_t seed = 7);

// A reuse spec on office goal (12, 15) that is slow by construction, not by
// the machine's speed: with gamma 0 the learned values carry no path to the
// goal, so most trials run all H = 1000 steps. It names the four policies of
// ImportOfficeLibrary as candidates, so that a rerun reuses the same library
// although more policies have joined it since.
pb::JobSpec SlowReuseSpec(int total_trials, uint64_t seed);

// A converged Q table for office task Omega_i (cached per process).
const QTable& ConvergedOfficePolicy(int i);

// ImportPolicy's client stream: sends `messages` in order (stopping early if
// the server has already answered), then returns the call's status.
grpc::Status ImportStream(pb::PolicyReuse::Stub& stub,
                          const std::vector<pb::ImportPolicyRequest>& messages,
                          pb::Policy* response);

// Imports `q` as policies/{id} for goal (x, y) of the office domain; the
// Try form returns the status instead of expecting OK.
grpc::Status TryImportOffice(pb::PolicyReuse::Stub& stub, const std::string& id, int x, int y,
                             const QTable& q, pb::Policy* response);
pb::Policy ImportOffice(pb::PolicyReuse::Stub& stub, const std::string& id, int x, int y,
                        const QTable& q);

// Imports the converged policies of Omega_1..Omega_4 as omega1..omega4.
void ImportOfficeLibrary(pb::PolicyReuse::Stub& stub);

// The Q values of a policy (FULL view).
std::vector<double> PolicyValues(pb::PolicyReuse::Stub& stub, const std::string& policy);

// An open w x h map: walls around, every inner cell free.
std::string OpenMap(int w, int h);

// Creates domains/{id} with `map`; returns the call's status.
grpc::Status CreateDomain(pb::PolicyReuse::Stub& stub, const std::string& id,
                          const std::string& map);

// The bytes ExportPolicy sends for `policy` in the binary format.
std::string ExportBinary(pb::PolicyReuse::Stub& stub, const std::string& policy);

// How many policies the library holds (up to 1000).
int PolicyCount(pb::PolicyReuse::Stub& stub);

// SubmitTask of `spec` (with `request_id`, when not empty); returns the
// call's status, the job in `*job` when given.
grpc::Status TrySubmit(pb::PolicyReuse::Stub& stub, const pb::JobSpec& spec, pb::Job* job = nullptr,
                       const std::string& request_id = "");
// The same, expecting OK.
pb::Job Submit(pb::PolicyReuse::Stub& stub, const pb::JobSpec& spec);

// Submits `spec` and waits until the job has SUCCEEDED (WaitForState).
pb::Job RunToEnd(pb::PolicyReuse::Stub& stub, const pb::JobSpec& spec);

// GetJob, expecting OK.
pb::Job GetJob(pb::PolicyReuse::Stub& stub, const std::string& job);

struct WatchResult {
  std::vector<pb::JobEvent> events;
  grpc::Status status;
};

// Watches until the stream ends, or until `max_events` were received (then
// the call is cancelled).
WatchResult Watch(pb::PolicyReuse::Stub& stub, const std::string& job, int64_t after = 0,
                  size_t max_events = SIZE_MAX);

// The same through WatchJobBatches, until the stream ends; every message
// must hold at least one event. `messages`, when given, gets their number.
WatchResult WatchBatches(pb::PolicyReuse::Stub& stub, const std::string& job, int64_t after = 0,
                         size_t* messages = nullptr);

// CancelJob; returns the call's status, the job in `*job` when given.
grpc::Status Cancel(pb::PolicyReuse::Stub& stub, const std::string& job, pb::Job* out = nullptr);

// Polls GetJob until the job is in `state` or 30 s pass.
pb::Job WaitForState(pb::PolicyReuse::Stub& stub, const std::string& job, pb::JobState state);

// Polls GetJob until the job has done at least `trials` trials, has ended,
// or 60 s pass; returns the job as last seen. Often enough (every 2 ms)
// that a test catches a short job while it runs.
pb::Job WaitForTrials(pb::PolicyReuse::Stub& stub, const std::string& job, int64_t trials);

// Expects sequences after+1, after+2, ... with no gap or duplicate.
void ExpectGapless(const std::vector<pb::JobEvent>& events, int64_t after = 0);

int CountTrialEvents(const std::vector<pb::JobEvent>& events);

class ServiceTest : public ::testing::Test {
 protected:
  explicit ServiceTest(std::vector<std::string> flags = {})
      : server_(dir_.path() + "/library.db", std::move(flags)) {}
  void SetUp() override {
    server_.Start();
    stub_ = server_.NewStub();
  }
  void Restart() {
    ASSERT_EQ(server_.Stop(), 0);
    server_.Start();
    stub_ = server_.NewStub();
  }

  TempDir dir_;
  ServerProcess server_;
  std::unique_ptr<pb::PolicyReuse::Stub> stub_;
};

}  // namespace policy_reuse::testing

#endif  // POLICY_REUSE_TESTS_SERVICE_TEST_UTIL_H_
