#include "tests/service/test_util.h"

#include <chrono>
#include <map>
#include <mutex>
#include <thread>

#include "common/converged_policy.h"
#include "common/environment.h"
#include "common/office.h"

namespace policy_reuse::testing {

pb::Task TaskAt(int x, int y) {
  pb::Task task;
  pb::Cell* c = task.add_goals();
  c->set_x(x);
  c->set_y(y);
  return task;
}

pb::JobSpec OfficeSpec(int x, int y, uint64_t seed) {
  pb::JobSpec spec;
  spec.set_domain("domains/office");
  *spec.mutable_task() = TaskAt(x, y);
  spec.mutable_seed()->set_value(seed);
  return spec;
}

pb::JobSpec SlowOfficeSpec(int x, int y, uint64_t seed) {
  pb::JobSpec spec = OfficeSpec(x, y, seed);
  spec.set_from_scratch(true);
  spec.mutable_total_trials()->set_value(1'000'000);
  spec.mutable_horizon()->set_value(1000);
  spec.mutable_gamma()->set_value(0);
  spec.set_skip_library(true);
  return spec;
}

pb::JobSpec SlowReuseSpec(int total_trials, uint64_t seed) {
  pb::JobSpec spec = OfficeSpec(12, 15, seed);
  spec.mutable_total_trials()->set_value(total_trials);
  spec.mutable_horizon()->set_value(1000);
  spec.mutable_gamma()->set_value(0);
  for (int i = 1; i <= 4; ++i) spec.add_candidate_policies("policies/omega" + std::to_string(i));
  return spec;
}

const QTable& ConvergedOfficePolicy(int i) {
  static std::mutex mu;
  static std::map<int, QTable> cache;
  std::lock_guard<std::mutex> lock(mu);
  auto it = cache.find(i);
  if (it == cache.end()) {
    Environment env = *Environment::Create(OfficeMap(), OfficePastTask(i));
    ConvergenceSchedule fast;
    fast.trials_per_alpha = 5000;  // Enough for a sensible policy; tests need no optimum.
    it = cache.emplace(i, LearnConvergedPolicy(env, 100 + i, fast)).first;
  }
  return it->second;
}

grpc::Status ImportStream(pb::PolicyReuse::Stub& stub,
                          const std::vector<pb::ImportPolicyRequest>& messages,
                          pb::Policy* response) {
  grpc::ClientContext context;
  std::unique_ptr<grpc::ClientWriter<pb::ImportPolicyRequest>> writer =
      stub.ImportPolicy(&context, response);
  for (const pb::ImportPolicyRequest& m : messages) {
    if (!writer->Write(m)) break;  // The server answered; Finish says how.
  }
  writer->WritesDone();
  return writer->Finish();
}

grpc::Status TryImportOffice(pb::PolicyReuse::Stub& stub, const std::string& id, int x, int y,
                             const QTable& q, pb::Policy* response) {
  pb::ImportPolicyRequest request;
  request.set_policy_id(id);
  pb::Policy* p = request.mutable_policy();
  p->set_domain("domains/office");
  *p->mutable_task() = TaskAt(x, y);
  p->mutable_q_table()->set_num_states(q.num_states());
  for (double v : q.values()) p->mutable_q_table()->add_values(v);
  return ImportStream(stub, {request}, response);
}

pb::Policy ImportOffice(pb::PolicyReuse::Stub& stub, const std::string& id, int x, int y,
                        const QTable& q) {
  pb::Policy response;
  grpc::Status s = TryImportOffice(stub, id, x, y, q, &response);
  EXPECT_TRUE(s.ok()) << s.error_message();
  return response;
}

std::vector<double> PolicyValues(pb::PolicyReuse::Stub& stub, const std::string& policy) {
  grpc::ClientContext context;
  pb::GetPolicyRequest request;
  request.set_name(policy);
  request.set_view(pb::POLICY_VIEW_FULL);
  pb::Policy p;
  const grpc::Status s = stub.GetPolicy(&context, request, &p);
  EXPECT_TRUE(s.ok()) << policy << ": " << s.error_message();
  return {p.q_table().values().begin(), p.q_table().values().end()};
}

void ImportOfficeLibrary(pb::PolicyReuse::Stub& stub) {
  for (int i = 1; i <= 4; ++i) {
    const Task t = OfficePastTask(i);
    ImportOffice(stub, "omega" + std::to_string(i), t.goals[0].x, t.goals[0].y,
                 ConvergedOfficePolicy(i));
  }
}

std::string OpenMap(int w, int h) {
  std::string text;
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) text += (x == 0 || y == 0 || x == w - 1 || y == h - 1) ? '#' : '.';
    text += '\n';
  }
  return text;
}

grpc::Status CreateDomain(pb::PolicyReuse::Stub& stub, const std::string& id,
                          const std::string& map) {
  pb::CreateDomainRequest request;
  request.set_domain_id(id);
  request.mutable_domain()->set_map_text(map);
  grpc::ClientContext context;
  pb::Domain out;
  return stub.CreateDomain(&context, request, &out);
}

std::string ExportBinary(pb::PolicyReuse::Stub& stub, const std::string& policy) {
  pb::ExportPolicyRequest request;
  request.set_name(policy);
  request.set_format(pb::EXPORT_FORMAT_BINARY);
  grpc::ClientContext context;
  auto reader = stub.ExportPolicy(&context, request);
  std::string out;
  for (pb::ExportPolicyResponse chunk; reader->Read(&chunk);) out += chunk.data();
  const grpc::Status s = reader->Finish();
  EXPECT_TRUE(s.ok()) << policy << ": " << s.error_message();
  return out;
}

int PolicyCount(pb::PolicyReuse::Stub& stub) {
  pb::ListPoliciesRequest request;
  request.set_page_size(1000);
  grpc::ClientContext context;
  pb::ListPoliciesResponse response;
  EXPECT_TRUE(stub.ListPolicies(&context, request, &response).ok());
  return response.policies_size();
}

grpc::Status TrySubmit(pb::PolicyReuse::Stub& stub, const pb::JobSpec& spec, pb::Job* job,
                       const std::string& request_id) {
  pb::SubmitTaskRequest request;
  *request.mutable_spec() = spec;
  request.set_request_id(request_id);
  grpc::ClientContext context;
  pb::Job ignored;
  return stub.SubmitTask(&context, request, job != nullptr ? job : &ignored);
}

pb::Job Submit(pb::PolicyReuse::Stub& stub, const pb::JobSpec& spec) {
  pb::Job job;
  const grpc::Status s = TrySubmit(stub, spec, &job);
  EXPECT_TRUE(s.ok()) << s.error_message();
  return job;
}

pb::Job RunToEnd(pb::PolicyReuse::Stub& stub, const pb::JobSpec& spec) {
  const pb::Job job = Submit(stub, spec);
  return WaitForState(stub, job.name(), pb::JOB_STATE_SUCCEEDED);
}

pb::Job GetJob(pb::PolicyReuse::Stub& stub, const std::string& job) {
  grpc::ClientContext context;
  pb::GetJobRequest request;
  request.set_name(job);
  pb::Job out;
  const grpc::Status s = stub.GetJob(&context, request, &out);
  EXPECT_TRUE(s.ok()) << job << ": " << s.error_message();
  return out;
}

WatchResult Watch(pb::PolicyReuse::Stub& stub, const std::string& job, int64_t after,
                  size_t max_events) {
  pb::WatchJobRequest request;
  request.set_name(job);
  request.set_after_sequence(after);
  grpc::ClientContext context;
  context.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(60));
  auto reader = stub.WatchJob(&context, request);
  WatchResult result;
  pb::JobEvent event;
  while (result.events.size() < max_events && reader->Read(&event)) result.events.push_back(event);
  if (result.events.size() >= max_events) context.TryCancel();
  result.status = reader->Finish();
  return result;
}

WatchResult WatchBatches(pb::PolicyReuse::Stub& stub, const std::string& job, int64_t after,
                         size_t* messages) {
  WatchResult out;
  pb::WatchJobBatchesRequest request;
  request.set_name(job);
  request.set_after_sequence(after);
  grpc::ClientContext context;
  context.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(60));
  auto reader = stub.WatchJobBatches(&context, request);
  pb::WatchJobBatchesResponse response;
  size_t n = 0;
  while (reader->Read(&response)) {
    EXPECT_GT(response.events_size(), 0);
    ++n;
    for (auto& e : *response.mutable_events()) out.events.push_back(std::move(e));
  }
  out.status = reader->Finish();
  if (messages != nullptr) *messages = n;
  return out;
}

grpc::Status Cancel(pb::PolicyReuse::Stub& stub, const std::string& job, pb::Job* out) {
  grpc::ClientContext context;
  pb::CancelJobRequest request;
  request.set_name(job);
  pb::Job ignored;
  return stub.CancelJob(&context, request, out != nullptr ? out : &ignored);
}

pb::Job WaitForState(pb::PolicyReuse::Stub& stub, const std::string& job, pb::JobState state) {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(30);
  pb::Job current;
  while (std::chrono::steady_clock::now() < deadline) {
    grpc::ClientContext context;
    pb::GetJobRequest request;
    request.set_name(job);
    if (stub.GetJob(&context, request, &current).ok() && current.state() == state) return current;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  ADD_FAILURE() << job << " never reached " << pb::JobState_Name(state) << "; it is "
                << pb::JobState_Name(current.state());
  return current;
}

pb::Job WaitForTrials(pb::PolicyReuse::Stub& stub, const std::string& job, int64_t trials) {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  for (;;) {
    pb::Job current = GetJob(stub, job);
    const pb::JobState state = current.state();
    const bool ended = state == pb::JOB_STATE_SUCCEEDED || state == pb::JOB_STATE_FAILED ||
                       state == pb::JOB_STATE_CANCELLED;
    if (current.progress().trials_done() >= trials || ended ||
        std::chrono::steady_clock::now() > deadline) {
      return current;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
}

void ExpectGapless(const std::vector<pb::JobEvent>& events, int64_t after) {
  for (size_t i = 0; i < events.size(); ++i) {
    ASSERT_EQ(events[i].sequence(), after + 1 + static_cast<int64_t>(i)) << "at index " << i;
  }
}

int CountTrialEvents(const std::vector<pb::JobEvent>& events) {
  int n = 0;
  for (const auto& e : events) n += e.has_trial() ? 1 : 0;
  return n;
}

}  // namespace policy_reuse::testing
