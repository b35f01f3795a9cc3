// The library's names and results: reserved policy ids, checksums a client
// can recompute, candidates that cannot vanish under a job, idempotent
// submission, and what a job says about how it spent its trials.
#include <string>
#include <vector>

#include "common/policy_codec.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/service/test_util.h"

namespace policy_reuse::testing {
namespace {

using ::testing::HasSubstr;

grpc::Status TryImport(pb::PolicyReuse::Stub& stub, const std::string& id, const QTable& q) {
  pb::Policy response;
  return TryImportOffice(stub, id, 3, 3, q, &response);
}

std::string Export(pb::PolicyReuse::Stub& stub, const std::string& name, pb::Policy* meta) {
  grpc::ClientContext context;
  pb::ExportPolicyRequest request;
  request.set_name(name);
  auto reader = stub.ExportPolicy(&context, request);
  std::string data;
  pb::ExportPolicyResponse chunk;
  while (reader->Read(&chunk)) {
    if (chunk.has_policy()) *meta = chunk.policy();
    data += chunk.data();
  }
  EXPECT_TRUE(reader->Finish().ok());
  return data;
}

// A long queued job: one worker, busy with a job that never ends by itself.
class LibraryTest : public ServiceTest {
 protected:
  LibraryTest() : ServiceTest({"--workers=1", "--queue_limit=3"}) {}

  // Keeps the only worker busy so that later jobs stay QUEUED.
  pb::Job Blocker() {
    pb::JobSpec spec = OfficeSpec(5, 5, 31);
    spec.set_from_scratch(true);
    spec.mutable_total_trials()->set_value(1000000);
    spec.set_skip_library(true);
    return Submit(*stub_, spec);
  }
  void CancelJob(const std::string& name) {
    grpc::ClientContext context;
    pb::CancelJobRequest request;
    request.set_name(name);
    pb::Job job;
    EXPECT_TRUE(stub_->CancelJob(&context, request, &job).ok());
  }
};

TEST_F(LibraryTest, ImportsCannotTakeTheIdsJobsLearnInto) {
  const grpc::Status s = TryImport(*stub_, "job-16", ConvergedOfficePolicy(1));
  EXPECT_EQ(s.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_THAT(s.error_message(), HasSubstr("policy_id"));
  pb::JobSpec spec = OfficeSpec(3, 3);
  spec.set_from_scratch(true);
  spec.set_policy_id("job-99");
  pb::Job job;
  EXPECT_EQ(TrySubmit(*stub_, spec, &job).error_code(), grpc::StatusCode::INVALID_ARGUMENT);
}

TEST_F(LibraryTest, PolicyIdIsReservedWhenTheJobIsAccepted) {
  const pb::Job blocker = Blocker();
  pb::JobSpec spec = OfficeSpec(3, 3);
  spec.set_from_scratch(true);
  spec.set_policy_id("mine");
  const pb::Job first = Submit(*stub_, spec);
  pb::Job second;
  const grpc::Status s = TrySubmit(*stub_, spec, &second);
  EXPECT_EQ(s.error_code(), grpc::StatusCode::ALREADY_EXISTS);
  EXPECT_THAT(s.error_message(), HasSubstr(first.name()));
  // An import cannot take it either, while the job is queued.
  EXPECT_EQ(TryImport(*stub_, "mine", ConvergedOfficePolicy(1)).error_code(),
            grpc::StatusCode::ALREADY_EXISTS);
  // The default id is in the spec from the start.
  pb::JobSpec unnamed = OfficeSpec(4, 4);
  unnamed.set_from_scratch(true);
  const pb::Job defaulted = Submit(*stub_, unnamed);
  EXPECT_EQ(defaulted.spec().policy_id(), "job-" + defaulted.name().substr(5));
  CancelJob(blocker.name());
  const pb::Job done = WaitForState(*stub_, first.name(), pb::JOB_STATE_SUCCEEDED);
  EXPECT_EQ(done.result().learned_policy(), "policies/mine");
  // A cancelled job frees its id.
  WaitForState(*stub_, defaulted.name(), pb::JOB_STATE_SUCCEEDED);
}

TEST_F(LibraryTest, CancelledJobFreesItsPolicyId) {
  const pb::Job blocker = Blocker();
  pb::JobSpec spec = OfficeSpec(3, 3);
  spec.set_from_scratch(true);
  spec.set_policy_id("freed");
  const pb::Job first = Submit(*stub_, spec);
  CancelJob(first.name());
  pb::Job again;
  EXPECT_TRUE(TrySubmit(*stub_, spec, &again).ok());
  CancelJob(blocker.name());
}

TEST_F(LibraryTest, ChecksumIsRecomputableFromTheExportAndDiffersBetweenTables) {
  ImportOfficeLibrary(*stub_);
  std::vector<uint32_t> checksums;
  for (int i = 1; i <= 4; ++i) {
    pb::Policy meta;
    const std::string data = Export(*stub_, "policies/omega" + std::to_string(i), &meta);
    ASSERT_GT(data.size(), 4u);
    EXPECT_EQ(meta.checksum(), Crc32(data.substr(0, data.size() - 4)));
    checksums.push_back(meta.checksum());
  }
  std::sort(checksums.begin(), checksums.end());
  EXPECT_EQ(std::unique(checksums.begin(), checksums.end()), checksums.end());
  EXPECT_NE(checksums.front(), 0x2144DF1Cu);  // Not the CRC residue.
  // A learned policy's too.
  pb::JobSpec spec = OfficeSpec(3, 3);
  spec.set_from_scratch(true);
  const pb::Job job = WaitForState(*stub_, Submit(*stub_, spec).name(), pb::JOB_STATE_SUCCEEDED);
  pb::Policy meta;
  const std::string data = Export(*stub_, job.result().learned_policy(), &meta);
  EXPECT_EQ(meta.checksum(), Crc32(data.substr(0, data.size() - 4)));
}

TEST_F(LibraryTest, CandidateOfAQueuedJobCannotBeDeleted) {
  ImportOfficeLibrary(*stub_);
  const pb::Job blocker = Blocker();
  const pb::Job queued = Submit(*stub_, OfficeSpec(12, 15));
  grpc::ClientContext context;
  pb::DeletePolicyRequest request;
  request.set_name("policies/omega2");
  google::protobuf::Empty empty;
  const grpc::Status s = stub_->DeletePolicy(&context, request, &empty);
  EXPECT_EQ(s.error_code(), grpc::StatusCode::FAILED_PRECONDITION);
  EXPECT_THAT(s.error_message(), HasSubstr(queued.name()));
  CancelJob(blocker.name());
  WaitForState(*stub_, queued.name(), pb::JOB_STATE_SUCCEEDED);
  grpc::ClientContext after;
  EXPECT_TRUE(stub_->DeletePolicy(&after, request, &empty).ok());
}

TEST_F(LibraryTest, RetryGetsTheSameJobEvenWhenTheQueueIsFullOrItEnded) {
  pb::JobSpec spec = OfficeSpec(3, 3);
  spec.set_from_scratch(true);
  spec.set_policy_id("once");
  pb::Job first;
  ASSERT_TRUE(TrySubmit(*stub_, spec, &first, "req-1").ok());
  WaitForState(*stub_, first.name(), pb::JOB_STATE_SUCCEEDED);
  pb::Job retry;
  // Its own policy id now exists: the retry must still get the job.
  ASSERT_TRUE(TrySubmit(*stub_, spec, &retry, "req-1").ok());
  EXPECT_EQ(retry.name(), first.name());
  EXPECT_EQ(retry.state(), pb::JOB_STATE_SUCCEEDED);
  // Fill the queue; a retry still gets its job.
  std::vector<pb::Job> blockers;
  for (int i = 0; i < 3; ++i) blockers.push_back(Blocker());
  ASSERT_TRUE(TrySubmit(*stub_, spec, &retry, "req-1").ok());
  EXPECT_EQ(retry.name(), first.name());
  // The same key with another spec is an error, not the first job.
  pb::JobSpec other = spec;
  other.mutable_seed()->set_value(99);
  const grpc::Status s = TrySubmit(*stub_, other, &retry, "req-1");
  EXPECT_EQ(s.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_THAT(s.error_message(), HasSubstr("request_id"));
  for (const pb::Job& b : blockers) CancelJob(b.name());
}

TEST_F(LibraryTest, EmptyLibraryLearningFromScratchIsSaid) {
  const pb::Job job = Submit(*stub_, OfficeSpec(3, 3));
  ASSERT_EQ(job.warnings_size(), 1);
  EXPECT_THAT(job.warnings(0), HasSubstr("from scratch"));
  const WatchResult events = Watch(*stub_, job.name(), 0, 1);
  ASSERT_EQ(events.events.size(), 1u);
  EXPECT_THAT(events.events[0].state_change().reason(), HasSubstr("from scratch"));
  // Asking for from-scratch explicitly is no surprise.
  pb::JobSpec scratch = OfficeSpec(3, 3);
  scratch.set_from_scratch(true);
  EXPECT_EQ(Submit(*stub_, scratch).warnings_size(), 0);
}

TEST_F(LibraryTest, ResultSaysHowSelectionTrialsWereShared) {
  ImportOfficeLibrary(*stub_);
  pb::JobSpec spec = OfficeSpec(12, 15);
  spec.mutable_selection_trials()->set_value(103);  // 25 each, 3 left over.
  spec.mutable_reuse_trials()->set_value(200);
  const pb::Job job = WaitForState(*stub_, Submit(*stub_, spec).name(), pb::JOB_STATE_SUCCEEDED);
  EXPECT_EQ(job.result().trials_per_candidate(), 25);
  EXPECT_EQ(job.result().reuse_phase_trials(), 203);
  for (const auto& score : job.result().scores()) EXPECT_EQ(score.trials(), 25);
}

}  // namespace
}  // namespace policy_reuse::testing
