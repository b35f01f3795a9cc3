// What generic gRPC tooling relies on: the standard health service, server
// reflection (v1alpha here; v1 and the grpcurl-style checks are in
// grpcurl_test.cc), bearer-token auth, and pagination.
#include "grpcpp/generic/generic_stub.h"
#include "gtest/gtest.h"
#include "tests/service/test_util.h"

namespace policy_reuse::testing {
namespace {

// Calls a unary method by name with a pre-serialized request.
grpc::Status RawUnary(grpc::Channel& channel, const std::string& method, const std::string& request,
                      std::string* response) {
  grpc::GenericStub stub(std::shared_ptr<grpc::Channel>(&channel, [](grpc::Channel*) {}));
  grpc::ClientContext context;
  grpc::ByteBuffer in(std::vector<grpc::Slice>{grpc::Slice(request)}.data(), 1);
  grpc::ByteBuffer out;
  grpc::Status status;
  std::mutex mu;
  std::condition_variable cv;
  bool done = false;
  stub.UnaryCall(&context, method, grpc::StubOptions(), &in, &out, [&](grpc::Status s) {
    std::lock_guard<std::mutex> lock(mu);
    status = s;
    done = true;
    cv.notify_one();
  });
  std::unique_lock<std::mutex> lock(mu);
  cv.wait(lock, [&] { return done; });
  std::vector<grpc::Slice> slices;
  if (status.ok()) {
    (void)out.Dump(&slices);
    for (auto& s : slices) response->append(reinterpret_cast<const char*>(s.begin()), s.size());
  }
  return status;
}

class ProtocolTest : public ServiceTest {};

TEST_F(ProtocolTest, HealthCheckServes) {
  std::string response;
  // HealthCheckRequest{service: ""} is the empty message.
  ASSERT_TRUE(RawUnary(*server_.channel(), "/grpc.health.v1.Health/Check", "", &response).ok());
  // HealthCheckResponse{status: SERVING (1)}: field 1, varint 1.
  EXPECT_EQ(response, std::string("\x08\x01", 2));
}

TEST_F(ProtocolTest, ReflectionListsTheService) {
  grpc::GenericStub stub(server_.channel());
  grpc::ClientContext context;
  grpc::CompletionQueue cq;
  auto call = stub.PrepareCall(
      &context, "/grpc.reflection.v1alpha.ServerReflection/ServerReflectionInfo", &cq);
  void* tag;
  bool ok;
  call->StartCall(reinterpret_cast<void*>(1));
  ASSERT_TRUE(cq.Next(&tag, &ok) && ok);
  // ServerReflectionRequest{list_services: ""}: field 7, length 0.
  grpc::Slice request(std::string("\x3a\x00", 2));
  grpc::ByteBuffer in(&request, 1);
  call->Write(in, reinterpret_cast<void*>(2));
  ASSERT_TRUE(cq.Next(&tag, &ok) && ok);
  grpc::ByteBuffer out;
  call->Read(&out, reinterpret_cast<void*>(3));
  ASSERT_TRUE(cq.Next(&tag, &ok) && ok);
  std::vector<grpc::Slice> slices;
  ASSERT_TRUE(out.Dump(&slices).ok());
  std::string bytes;
  for (auto& s : slices) bytes.append(reinterpret_cast<const char*>(s.begin()), s.size());
  EXPECT_NE(bytes.find("policyreuse.v1.PolicyReuse"), std::string::npos);
  EXPECT_NE(bytes.find("grpc.health.v1.Health"), std::string::npos);
  context.TryCancel();
  grpc::Status status;  // Filled in before tag 4 comes back below.
  call->Finish(&status, reinterpret_cast<void*>(4));
  while (cq.Next(&tag, &ok) && tag != reinterpret_cast<void*>(4)) {
  }
  cq.Shutdown();
  while (cq.Next(&tag, &ok)) {
  }
}

TEST_F(ProtocolTest, ListsPageThroughEveryItemOnce) {
  for (int i = 0; i < 7; ++i) {
    pb::JobSpec spec = OfficeSpec(12, 15, i);
    spec.mutable_total_trials()->set_value(5);
    spec.set_from_scratch(true);
    spec.set_policy_id("pol-" + std::to_string(i));
    (*spec.mutable_policy_labels())["parity"] = i % 2 == 0 ? "even" : "odd";
    WaitForState(*stub_, Submit(*stub_, spec).name(), pb::JOB_STATE_SUCCEEDED);
  }
  std::vector<std::string> names;
  std::string token;
  do {
    grpc::ClientContext context;
    pb::ListPoliciesRequest request;
    request.set_page_size(3);
    request.set_page_token(token);
    pb::ListPoliciesResponse response;
    ASSERT_TRUE(stub_->ListPolicies(&context, request, &response).ok());
    EXPECT_LE(response.policies_size(), 3);
    for (const auto& p : response.policies()) names.push_back(p.name());
    token = response.next_page_token();
  } while (!token.empty());
  ASSERT_EQ(names.size(), 7u);
  for (int i = 0; i < 7; ++i) EXPECT_EQ(names[i], "policies/pol-" + std::to_string(i));

  grpc::ClientContext context;
  pb::ListJobsRequest jobs_request;
  jobs_request.set_state(pb::JOB_STATE_SUCCEEDED);
  jobs_request.set_page_size(5);
  pb::ListJobsResponse jobs;
  ASSERT_TRUE(stub_->ListJobs(&context, jobs_request, &jobs).ok());
  EXPECT_EQ(jobs.jobs_size(), 5);
  EXPECT_FALSE(jobs.next_page_token().empty());

  // Filters by label and by task.
  {
    grpc::ClientContext context;
    pb::ListPoliciesRequest by_label;
    (*by_label.mutable_labels())["parity"] = "odd";
    pb::ListPoliciesResponse odd;
    ASSERT_TRUE(stub_->ListPolicies(&context, by_label, &odd).ok());
    ASSERT_EQ(odd.policies_size(), 3);
    EXPECT_EQ(odd.policies(0).name(), "policies/pol-1");
    EXPECT_EQ(odd.policies(2).labels().at("parity"), "odd");
  }
  grpc::ClientContext c2;
  pb::ListPoliciesRequest by_task;
  *by_task.mutable_task() = TaskAt(1, 1);
  pb::ListPoliciesResponse none;
  ASSERT_TRUE(stub_->ListPolicies(&c2, by_task, &none).ok());
  EXPECT_EQ(none.policies_size(), 0);
  grpc::ClientContext c3;
  *by_task.mutable_task() = TaskAt(12, 15);
  pb::ListPoliciesResponse all;
  ASSERT_TRUE(stub_->ListPolicies(&c3, by_task, &all).ok());
  EXPECT_EQ(all.policies_size(), 7);
}

class AuthTest : public ServiceTest {
 protected:
  AuthTest() : ServiceTest({"--auth_token=s3cret"}) {}
};

TEST_F(AuthTest, CallsNeedTheBearerToken) {
  {
    grpc::ClientContext context;
    pb::ListDomainsResponse out;
    const grpc::Status s = stub_->ListDomains(&context, pb::ListDomainsRequest(), &out);
    EXPECT_EQ(s.error_code(), grpc::StatusCode::UNAUTHENTICATED);
  }
  {
    grpc::ClientContext context;
    context.AddMetadata("authorization", "Bearer wrong");
    pb::ListDomainsResponse out;
    EXPECT_EQ(stub_->ListDomains(&context, pb::ListDomainsRequest(), &out).error_code(),
              grpc::StatusCode::UNAUTHENTICATED);
  }
  grpc::ClientContext context;
  context.AddMetadata("authorization", "Bearer s3cret");
  pb::ListDomainsResponse out;
  ASSERT_TRUE(stub_->ListDomains(&context, pb::ListDomainsRequest(), &out).ok());
  ASSERT_EQ(out.domains_size(), 1);
  EXPECT_EQ(out.domains(0).name(), "domains/office");
  EXPECT_TRUE(out.domains(0).builtin());
}

}  // namespace
}  // namespace policy_reuse::testing
