#include "server/jobs.h"

#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "google/protobuf/io/coded_stream.h"
#include "google/protobuf/io/zero_copy_stream_impl_lite.h"
#include "server/names.h"
#include "server/paging.h"

namespace policy_reuse::server {
namespace {

// Store rows read per query when filling a list page.
constexpr int kJobChunk = 50;

// Bytes that are equal for equal messages (map order included), to tell a
// retried request from a different one.
std::string DeterministicBytes(const google::protobuf::Message& message) {
  std::string out;
  google::protobuf::io::StringOutputStream stream(&out);
  google::protobuf::io::CodedOutputStream coded(&stream);
  coded.SetSerializationDeterministic(true);
  message.SerializeToCodedStream(&coded);
  coded.Trim();
  return out;
}

}  // namespace

absl::StatusOr<pb::Job> Jobs::SubmitTask(const pb::SubmitTaskRequest& request) {
  if (!request.has_spec()) return absl::InvalidArgumentError("spec is required");
  if (request.request_id().size() > 128) {
    return absl::InvalidArgumentError("request_id is longer than 128 bytes");
  }
  // A retry gets the job its first try made, before anything that could
  // refuse it now (validation against today's library, the queue limit).
  const std::string fingerprint = DeterministicBytes(request.spec());
  if (!request.request_id().empty()) {
    auto earlier = store_.FindJobByRequestId(request.request_id(), fingerprint);
    if (earlier.ok() || !absl::IsNotFound(earlier.status())) return earlier;
  }
  auto spec = NormalizeJobSpec(request.spec(), store_, options_.limits);
  if (!spec.ok()) return spec.status();
  std::vector<std::string> warnings;
  if (!request.spec().from_scratch() && spec->from_scratch()) {
    warnings.push_back(absl::StrCat("the library has no policy of ", spec->domain(),
                                    " to reuse, so the task is learned from scratch"));
  }
  return scheduler_.Submit(*spec, request.request_id(), fingerprint, warnings);
}

absl::StatusOr<pb::Job> Jobs::GetJob(const pb::GetJobRequest& request) {
  auto id = ParseJobName("name", request.name());
  if (!id.ok()) return id.status();
  return store_.GetJob(*id);
}

absl::StatusOr<pb::SimilarityMatrix> Jobs::GetSimilarityMatrix(const pb::GetJobRequest& request) {
  auto job = GetJob(request);
  if (!job.ok()) return job.status();
  if (!job->spec().has_similarity()) {
    return absl::FailedPreconditionError(
        absl::StrCat(job->name(), " is not a similarity job (JobSpec.similarity)"));
  }
  if (job->state() != pb::JOB_STATE_SUCCEEDED) {
    return absl::FailedPreconditionError(
        absl::StrCat(job->name(), " is ", pb::JobState_Name(job->state()),
                     "; its matrix is there once it has SUCCEEDED"));
  }
  return job->result().similarity_matrix();
}

absl::StatusOr<pb::ListJobsResponse> Jobs::ListJobs(const pb::ListJobsRequest& request) {
  if (!pb::JobState_IsValid(request.state())) {
    return absl::InvalidArgumentError("state is not a known JobState");
  }
  auto page = ReadListPage<pb::Job>(
      "jobs", absl::StrCat(request.state()), request.page_size(), request.page_token(),
      PageBudgetBytes(options_.max_message_bytes), kJobChunk,
      [&](int n, const std::string& after) { return store_.ListJobs(request.state(), n, after); },
      [](const pb::Job& j) { return IdOfName(j.name()); });
  if (!page.ok()) return page.status();
  pb::ListJobsResponse response;
  for (pb::Job& j : page->items) *response.add_jobs() = std::move(j);
  response.set_next_page_token(std::move(page->next_page_token));
  return response;
}

absl::StatusOr<pb::Job> Jobs::CancelJob(const pb::CancelJobRequest& request) {
  auto id = ParseJobName("name", request.name());
  if (!id.ok()) return id.status();
  return scheduler_.Cancel(*id);
}

absl::Status Jobs::DeleteJob(const pb::DeleteJobRequest& request) {
  auto id = ParseJobName("name", request.name());
  if (!id.ok()) return id.status();
  return store_.DeleteJob(*id);
}

absl::StatusOr<WatchTarget> Jobs::ResolveWatch(const std::string& name, int64_t after_sequence) {
  auto id = ParseJobName("name", name);
  if (!id.ok()) return id.status();
  if (after_sequence < 0) {
    return absl::InvalidArgumentError(
        absl::StrCat("after_sequence is ", after_sequence, "; it must not be negative"));
  }
  return WatchTarget{*id, after_sequence};
}

}  // namespace policy_reuse::server
