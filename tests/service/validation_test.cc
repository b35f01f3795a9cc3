// Every RPC validates its request: the right status code, a message naming
// the field, and nothing changed in the library.
#include <functional>

#include "common/office.h"
#include "gtest/gtest.h"
#include "tests/service/test_util.h"

namespace policy_reuse::testing {
namespace {

class ValidationTest : public ServiceTest {};

struct SpecCase {
  const char* name;
  std::function<void(pb::JobSpec&)> mutate;
  grpc::StatusCode code;
  const char* message_part;
};

TEST_F(ValidationTest, SubmitTaskRejectsBadSpecs) {
  ImportOfficeLibrary(*stub_);
  const std::vector<SpecCase> cases = {
      {"no domain", [](pb::JobSpec& s) { s.clear_domain(); }, grpc::StatusCode::INVALID_ARGUMENT,
       "spec.domain is required"},
      {"bad domain name", [](pb::JobSpec& s) { s.set_domain("office"); },
       grpc::StatusCode::INVALID_ARGUMENT, "spec.domain"},
      {"unknown domain", [](pb::JobSpec& s) { s.set_domain("domains/mars"); },
       grpc::StatusCode::NOT_FOUND, "domains/mars"},
      {"no goal", [](pb::JobSpec& s) { s.clear_task(); }, grpc::StatusCode::INVALID_ARGUMENT,
       "spec.task.goals"},
      {"goal in a wall", [](pb::JobSpec& s) { *s.mutable_task() = TaskAt(8, 1); },
       grpc::StatusCode::INVALID_ARGUMENT, "wall"},
      {"goal off the map", [](pb::JobSpec& s) { *s.mutable_task() = TaskAt(30, 5); },
       grpc::StatusCode::INVALID_ARGUMENT, "outside"},
      {"psi above 1", [](pb::JobSpec& s) { s.mutable_psi()->set_value(1.5); },
       grpc::StatusCode::INVALID_ARGUMENT, "spec.psi"},
      {"negative upsilon", [](pb::JobSpec& s) { s.mutable_upsilon()->set_value(-0.1); },
       grpc::StatusCode::INVALID_ARGUMENT, "spec.upsilon"},
      {"alpha zero", [](pb::JobSpec& s) { s.mutable_alpha()->set_value(0); },
       grpc::StatusCode::INVALID_ARGUMENT, "spec.alpha"},
      {"gamma NaN", [](pb::JobSpec& s) { s.mutable_gamma()->set_value(std::nan("")); },
       grpc::StatusCode::INVALID_ARGUMENT, "spec.gamma"},
      {"horizon zero", [](pb::JobSpec& s) { s.mutable_horizon()->set_value(0); },
       grpc::StatusCode::INVALID_ARGUMENT, "spec.horizon"},
      {"absurd trials", [](pb::JobSpec& s) { s.mutable_total_trials()->set_value(2000000000); },
       grpc::StatusCode::INVALID_ARGUMENT, "spec.total_trials"},
      // With candidates named (a default submit takes the prior's top m
      // instead: methods_test.cc).
      {"K_s below n",
       [](pb::JobSpec& s) {
         for (int i = 1; i <= 4; ++i)
           s.add_candidate_policies("policies/omega" + std::to_string(i));
         s.mutable_selection_trials()->set_value(3);
       },
       grpc::StatusCode::INVALID_ARGUMENT, "spec.selection_trials"},
      {"K != K_s + K_r",
       [](pb::JobSpec& s) {
         s.mutable_total_trials()->set_value(100);
         s.mutable_selection_trials()->set_value(40);
         s.mutable_reuse_trials()->set_value(40);
       },
       grpc::StatusCode::INVALID_ARGUMENT, "spec.total_trials"},
      {"K_s above K",
       [](pb::JobSpec& s) {
         s.mutable_total_trials()->set_value(100);
         s.mutable_selection_trials()->set_value(200);
       },
       grpc::StatusCode::INVALID_ARGUMENT, "spec.selection_trials"},
      {"unknown candidate", [](pb::JobSpec& s) { s.add_candidate_policies("policies/ghost"); },
       grpc::StatusCode::NOT_FOUND, "spec.candidate_policies[0]"},
      {"malformed candidate", [](pb::JobSpec& s) { s.add_candidate_policies("omega1"); },
       grpc::StatusCode::INVALID_ARGUMENT, "spec.candidate_policies[0]"},
      {"repeated candidate",
       [](pb::JobSpec& s) {
         s.add_candidate_policies("policies/omega1");
         s.add_candidate_policies("policies/omega1");
       },
       grpc::StatusCode::INVALID_ARGUMENT, "spec.candidate_policies[1]"},
      {"scratch with candidates",
       [](pb::JobSpec& s) {
         s.set_from_scratch(true);
         s.add_candidate_policies("policies/omega1");
       },
       grpc::StatusCode::INVALID_ARGUMENT, "spec.candidate_policies"},
      {"taken policy id", [](pb::JobSpec& s) { s.set_policy_id("omega1"); },
       grpc::StatusCode::ALREADY_EXISTS, "spec.policy_id"},
      {"bad policy id", [](pb::JobSpec& s) { s.set_policy_id("Has Spaces"); },
       grpc::StatusCode::INVALID_ARGUMENT, "spec.policy_id"},
      {"bad label key", [](pb::JobSpec& s) { (*s.mutable_policy_labels())["BAD KEY"] = "x"; },
       grpc::StatusCode::INVALID_ARGUMENT, "spec.policy_labels"},
  };
  for (const SpecCase& c : cases) {
    pb::JobSpec spec = OfficeSpec(12, 15);
    c.mutate(spec);
    const grpc::Status s = TrySubmit(*stub_, spec);
    EXPECT_EQ(s.error_code(), c.code) << c.name << ": " << s.error_message();
    EXPECT_NE(s.error_message().find(c.message_part), std::string::npos)
        << c.name << ": '" << s.error_message() << "' lacks '" << c.message_part << "'";
  }
  // Nothing was queued by any of them.
  grpc::ClientContext context;
  pb::ListJobsResponse jobs;
  ASSERT_TRUE(stub_->ListJobs(&context, pb::ListJobsRequest(), &jobs).ok());
  EXPECT_EQ(jobs.jobs_size(), 0);

  pb::SubmitTaskRequest no_spec;
  grpc::ClientContext c2;
  pb::Job job;
  const grpc::Status s = stub_->SubmitTask(&c2, no_spec, &job);
  EXPECT_EQ(s.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_NE(s.error_message().find("spec"), std::string::npos);
}

TEST_F(ValidationTest, ImportPolicyRejectsBadTables) {
  const QTable& good = ConvergedOfficePolicy(1);
  const auto import = [&](const std::function<void(pb::ImportPolicyRequest&)>& mutate) {
    pb::ImportPolicyRequest request;
    request.set_policy_id("p");
    pb::Policy* p = request.mutable_policy();
    p->set_domain("domains/office");
    *p->mutable_task() = TaskAt(18, 14);
    p->mutable_q_table()->set_num_states(504);
    for (double v : good.values()) p->mutable_q_table()->add_values(v);
    mutate(request);
    pb::Policy out;
    return ImportStream(*stub_, {request}, &out);
  };
  struct Case {
    const char* name;
    std::function<void(pb::ImportPolicyRequest&)> mutate;
    grpc::StatusCode code;
    const char* part;
  };
  const std::vector<Case> cases = {
      {"wrong state count",
       [](auto& r) { r.mutable_policy()->mutable_q_table()->set_num_states(500); },
       grpc::StatusCode::INVALID_ARGUMENT, "policy.q_table.num_states"},
      {"short values",
       [](auto& r) { r.mutable_policy()->mutable_q_table()->mutable_values()->RemoveLast(); },
       grpc::StatusCode::INVALID_ARGUMENT, "policy.q_table.values"},
      {"infinite value",
       [](auto& r) { r.mutable_policy()->mutable_q_table()->set_values(7, INFINITY); },
       grpc::StatusCode::INVALID_ARGUMENT, "policy.q_table.values[7]"},
      {"goal in wall", [](auto& r) { *r.mutable_policy()->mutable_task() = TaskAt(0, 0); },
       grpc::StatusCode::INVALID_ARGUMENT, "policy.task"},
      {"unknown domain", [](auto& r) { r.mutable_policy()->set_domain("domains/nope"); },
       grpc::StatusCode::NOT_FOUND, "policy.domain"},
      {"bad id", [](auto& r) { r.set_policy_id("-x"); }, grpc::StatusCode::INVALID_ARGUMENT,
       "policy_id"},
  };
  for (const Case& c : cases) {
    const grpc::Status s = import(c.mutate);
    EXPECT_EQ(s.error_code(), c.code) << c.name << ": " << s.error_message();
    EXPECT_NE(s.error_message().find(c.part), std::string::npos)
        << c.name << ": " << s.error_message();
  }
  ASSERT_TRUE(import([](auto&) {}).ok());
  const grpc::Status again = import([](auto&) {});
  EXPECT_EQ(again.error_code(), grpc::StatusCode::ALREADY_EXISTS);
  EXPECT_NE(again.error_message().find("policies/p"), std::string::npos);
}

TEST_F(ValidationTest, DomainsValidateMapsAndProtectUse) {
  const auto create = [&](const std::string& id, const std::string& map) {
    return CreateDomain(*stub_, id, map);
  };
  EXPECT_EQ(create("ragged", "####\n#..#\n#.#\n####\n").error_code(),
            grpc::StatusCode::INVALID_ARGUMENT);
  const grpc::Status unknown = create("odd", "####\n#.x#\n####\n");
  EXPECT_EQ(unknown.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_NE(unknown.error_message().find("domain.map_text"), std::string::npos);
  EXPECT_EQ(create("open", "####\n...#\n####\n").error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_EQ(create("Bad_Id", "###\n#.#\n###\n").error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  ASSERT_TRUE(create("tiny", "#####\n#...#\n#####\n").ok());
  EXPECT_EQ(create("tiny", "#####\n#...#\n#####\n").error_code(), grpc::StatusCode::ALREADY_EXISTS);

  // In use by a job: cannot be deleted; the built-in office never can.
  pb::JobSpec spec;
  spec.set_domain("domains/tiny");
  *spec.mutable_task() = TaskAt(3, 1);
  spec.mutable_total_trials()->set_value(10);
  const pb::Job job = Submit(*stub_, spec);
  WaitForState(*stub_, job.name(), pb::JOB_STATE_SUCCEEDED);
  const auto remove = [&](const std::string& name) {
    pb::DeleteDomainRequest request;
    request.set_name(name);
    grpc::ClientContext context;
    google::protobuf::Empty out;
    return stub_->DeleteDomain(&context, request, &out);
  };
  const grpc::Status used = remove("domains/tiny");
  EXPECT_EQ(used.error_code(), grpc::StatusCode::FAILED_PRECONDITION) << used.error_message();
  EXPECT_EQ(remove("domains/office").error_code(), grpc::StatusCode::FAILED_PRECONDITION);
  EXPECT_EQ(remove("domains/none").error_code(), grpc::StatusCode::NOT_FOUND);
  // Once its job is deleted, the domain goes too (the job learned a policy
  // there, so that goes first).
  {
    grpc::ClientContext context;
    pb::DeleteJobRequest request;
    request.set_name(job.name());
    google::protobuf::Empty out;
    ASSERT_TRUE(stub_->DeleteJob(&context, request, &out).ok());
  }
  {
    grpc::ClientContext context;
    pb::DeletePolicyRequest request;
    request.set_name("policies/job-" + job.name().substr(5));
    google::protobuf::Empty out;
    ASSERT_TRUE(stub_->DeletePolicy(&context, request, &out).ok());
  }
  EXPECT_TRUE(remove("domains/tiny").ok());
  EXPECT_EQ(Watch(*stub_, job.name()).status.error_code(), grpc::StatusCode::NOT_FOUND);
  ASSERT_TRUE(create("spare", "#####\n#...#\n#####\n").ok());
  EXPECT_TRUE(remove("domains/spare").ok());
}

TEST_F(ValidationTest, ListCallsValidatePaging) {
  grpc::ClientContext c1;
  pb::ListPoliciesRequest bad_size;
  bad_size.set_page_size(-1);
  pb::ListPoliciesResponse out;
  EXPECT_EQ(stub_->ListPolicies(&c1, bad_size, &out).error_code(),
            grpc::StatusCode::INVALID_ARGUMENT);
  grpc::ClientContext c2;
  pb::ListJobsRequest bad_token;
  bad_token.set_page_token("garbage!");
  pb::ListJobsResponse jobs;
  const grpc::Status s = stub_->ListJobs(&c2, bad_token, &jobs);
  EXPECT_EQ(s.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_NE(s.error_message().find("page_token"), std::string::npos);
}

}  // namespace
}  // namespace policy_reuse::testing
