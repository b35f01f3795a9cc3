// Requests the service used to accept or answer unhelpfully: unknown enum
// values, invalid UTF-8, non-canonical job names, page tokens from another
// list, unnamed NOT_FOUND fields, unusable domains, and error messages that
// echo a huge value.
#include "gtest/gtest.h"
#include "tests/service/test_util.h"

namespace policy_reuse::testing {
namespace {

class StrictnessTest : public ServiceTest {};

TEST_F(StrictnessTest, UnknownPolicyViewIsRefused) {
  ImportOffice(*stub_, "omega1", 3, 3, ConvergedOfficePolicy(1));
  pb::GetPolicyRequest request;
  request.set_name("policies/omega1");
  request.set_view(static_cast<pb::PolicyView>(99));
  grpc::ClientContext context;
  pb::Policy out;
  const grpc::Status s = stub_->GetPolicy(&context, request, &out);
  EXPECT_EQ(s.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_NE(s.error_message().find("view"), std::string::npos) << s.error_message();
}

TEST_F(StrictnessTest, InvalidUtf8IsInvalidArgumentWithAMessage) {
  pb::GetDomainRequest request;
  request.set_name("domains/\xff\xfe");  // Serializes (with a logged warning); does not parse.
  grpc::ClientContext context;
  pb::Domain out;
  const grpc::Status s = stub_->GetDomain(&context, request, &out);
  EXPECT_EQ(s.error_code(), grpc::StatusCode::INVALID_ARGUMENT) << s.error_message();
  EXPECT_NE(s.error_message().find("policyreuse.v1.GetDomainRequest"), std::string::npos)
      << s.error_message();
  EXPECT_NE(s.error_message().find("UTF-8"), std::string::npos) << s.error_message();
}

TEST_F(StrictnessTest, JobNamesMustBeCanonicalDecimal) {
  pb::JobSpec spec = OfficeSpec(12, 15);
  spec.set_from_scratch(true);
  spec.mutable_total_trials()->set_value(5);
  ASSERT_EQ(Submit(*stub_, spec).name(), "jobs/1");
  for (const char* name : {"jobs/+1", "jobs/ 1", "jobs/0001", "jobs/01", "jobs/1 ", "jobs/0",
                           "jobs/-1", "jobs/99999999999999999999"}) {
    grpc::ClientContext context;
    pb::GetJobRequest request;
    request.set_name(name);
    pb::Job out;
    EXPECT_EQ(stub_->GetJob(&context, request, &out).error_code(),
              grpc::StatusCode::INVALID_ARGUMENT)
        << name;
  }
  grpc::ClientContext context;
  pb::GetJobRequest request;
  request.set_name("jobs/1");
  pb::Job out;
  EXPECT_TRUE(stub_->GetJob(&context, request, &out).ok());
}

TEST_F(StrictnessTest, PageTokensAreBoundToTheirListAndFilter) {
  ImportOfficeLibrary(*stub_);
  pb::ListPoliciesRequest policies;
  policies.set_page_size(1);
  grpc::ClientContext c1;
  pb::ListPoliciesResponse first;
  ASSERT_TRUE(stub_->ListPolicies(&c1, policies, &first).ok());
  ASSERT_FALSE(first.next_page_token().empty());

  // The same list and filter: fine.
  policies.set_page_token(first.next_page_token());
  grpc::ClientContext c2;
  pb::ListPoliciesResponse second;
  ASSERT_TRUE(stub_->ListPolicies(&c2, policies, &second).ok());
  ASSERT_EQ(second.policies_size(), 1);
  EXPECT_NE(second.policies(0).name(), first.policies(0).name());

  // Another filter on the same list.
  policies.set_domain("domains/office");
  grpc::ClientContext c3;
  pb::ListPoliciesResponse out;
  grpc::Status s = stub_->ListPolicies(&c3, policies, &out);
  EXPECT_EQ(s.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_NE(s.error_message().find("page_token"), std::string::npos) << s.error_message();

  // Another list.
  pb::ListDomainsRequest domains;
  domains.set_page_token(first.next_page_token());
  grpc::ClientContext c4;
  pb::ListDomainsResponse d;
  EXPECT_EQ(stub_->ListDomains(&c4, domains, &d).error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  pb::ListJobsRequest jobs;
  jobs.set_page_token(first.next_page_token());
  grpc::ClientContext c5;
  pb::ListJobsResponse j;
  EXPECT_EQ(stub_->ListJobs(&c5, jobs, &j).error_code(), grpc::StatusCode::INVALID_ARGUMENT);
}

TEST_F(StrictnessTest, JobTokensAreBoundToTheStateFilter) {
  for (int i = 0; i < 3; ++i) {
    pb::JobSpec spec = OfficeSpec(12, 15, i + 1);
    spec.set_from_scratch(true);
    spec.mutable_total_trials()->set_value(5);
    spec.set_skip_library(true);
    WaitForState(*stub_, Submit(*stub_, spec).name(), pb::JOB_STATE_SUCCEEDED);
  }
  pb::ListJobsRequest request;
  request.set_page_size(1);
  request.set_state(pb::JOB_STATE_SUCCEEDED);
  grpc::ClientContext c1;
  pb::ListJobsResponse first;
  ASSERT_TRUE(stub_->ListJobs(&c1, request, &first).ok());
  ASSERT_FALSE(first.next_page_token().empty());
  request.set_page_token(first.next_page_token());
  request.set_state(pb::JOB_STATE_FAILED);
  grpc::ClientContext c2;
  pb::ListJobsResponse out;
  EXPECT_EQ(stub_->ListJobs(&c2, request, &out).error_code(), grpc::StatusCode::INVALID_ARGUMENT);
}

TEST_F(StrictnessTest, UnknownDomainNamesTheField) {
  pb::SubmitTaskRequest request;
  *request.mutable_spec() = OfficeSpec(12, 15);
  request.mutable_spec()->set_domain("domains/nowhere");
  grpc::ClientContext context;
  pb::Job out;
  const grpc::Status s = stub_->SubmitTask(&context, request, &out);
  EXPECT_EQ(s.error_code(), grpc::StatusCode::NOT_FOUND);
  EXPECT_NE(s.error_message().find("spec.domain"), std::string::npos) << s.error_message();
}

TEST_F(StrictnessTest, ADomainNeedsAGoalAndAStartCell) {
  for (const char* map : {"###\n#.#\n###\n", "#####\n#...#\n#####\n"}) {
    pb::CreateDomainRequest request;
    request.set_domain_id("tiny");
    request.mutable_domain()->set_map_text(map);
    grpc::ClientContext context;
    pb::Domain out;
    const grpc::Status s = stub_->CreateDomain(&context, request, &out);
    if (std::string(map).find("...") != std::string::npos) {
      EXPECT_TRUE(s.ok()) << s.error_message();
    } else {
      EXPECT_EQ(s.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
      EXPECT_NE(s.error_message().find("domain.map_text"), std::string::npos) << s.error_message();
    }
  }
}

// A 10,000-character id used to come back whole in the status, which then
// exceeded the client's metadata limit and was replaced by a transport
// error.
TEST_F(StrictnessTest, ErrorsEchoABoundedPrefix) {
  const std::string huge(10000, 'x');
  {
    grpc::ClientContext context;
    pb::GetJobRequest request;
    request.set_name(huge);
    pb::Job out;
    const grpc::Status s = stub_->GetJob(&context, request, &out);
    EXPECT_EQ(s.error_code(), grpc::StatusCode::INVALID_ARGUMENT) << s.error_message();
    EXPECT_LT(s.error_message().size(), 300u);
    EXPECT_NE(s.error_message().find("10000 bytes"), std::string::npos) << s.error_message();
  }
  {
    grpc::ClientContext context;
    pb::CreateDomainRequest request;
    request.set_domain_id(huge);
    request.mutable_domain()->set_map_text("####\n#..#\n####\n");
    pb::Domain out;
    const grpc::Status s = stub_->CreateDomain(&context, request, &out);
    EXPECT_EQ(s.error_code(), grpc::StatusCode::INVALID_ARGUMENT) << s.error_message();
    EXPECT_LT(s.error_message().size(), 300u);
  }
  {
    grpc::ClientContext context;
    pb::ListPoliciesRequest request;
    (*request.mutable_labels())[huge] = "v";
    pb::ListPoliciesResponse out;
    const grpc::Status s = stub_->ListPolicies(&context, request, &out);
    EXPECT_EQ(s.error_code(), grpc::StatusCode::INVALID_ARGUMENT) << s.error_message();
    EXPECT_LT(s.error_message().size(), 300u);
  }
}

}  // namespace
}  // namespace policy_reuse::testing
