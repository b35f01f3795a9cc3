// The HTTP JSON API of a real prserver (--http_listen) on loopback: every
// route, the errors of bad input, body limits and auth.
#include <fstream>
#include <thread>

#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "absl/time/clock.h"
#include "gtest/gtest.h"
#include "nlohmann/json.hpp"
#include "tests/web/http_client.h"

namespace policy_reuse::testing {
namespace {

using nlohmann::json;

constexpr char kSubmit[] =
    R"({"spec":{"domain":"domains/office","task":{"goals":[{"x":12,"y":15}]},"totalTrials":400,"seed":7}})";

json Body(const httplib::Result& r) {
  EXPECT_TRUE(r) << httplib::to_string(r.error());
  if (!r) return json();
  return json::parse(r->body, nullptr, /*allow_exceptions=*/false);
}

// The job's JSON once it has ended.
json WaitForEnd(httplib::Client& client, const std::string& job) {
  const absl::Time deadline = absl::Now() + absl::Seconds(60);
  json j;
  while (absl::Now() < deadline) {
    j = Body(client.Get("/api/" + job));
    const std::string state = j.value("state", "");
    if (state != "JOB_STATE_QUEUED" && state != "JOB_STATE_RUNNING") return j;
    absl::SleepFor(absl::Milliseconds(50));
  }
  ADD_FAILURE() << job << " did not end: " << j.dump();
  return j;
}

// An error response: the status and that its message mentions `word`.
void ExpectError(const httplib::Result& r, int status, const std::string& word) {
  ASSERT_TRUE(r) << httplib::to_string(r.error());
  EXPECT_EQ(r->status, status) << r->body;
  EXPECT_EQ(r->get_header_value("Content-Type"), "application/json");
  const json j = json::parse(r->body, nullptr, false);
  ASSERT_TRUE(j.contains("error")) << r->body;
  EXPECT_EQ(j["error"]["code"], status);
  EXPECT_TRUE(absl::StrContains(j["error"]["message"].get<std::string>(), word))
      << "'" << word << "' not in " << r->body;
}

class HttpApiTest : public ::testing::Test {
 protected:
  void SetUp() override {
    ASSERT_TRUE(server_.Start().ok());
    client_ = server_.Client();
  }
  HttpPrserver server_;
  std::unique_ptr<httplib::Client> client_;
};

TEST_F(HttpApiTest, DomainsPoliciesAndJobsAsJson) {
  json domains = Body(client_->Get("/api/domains"));
  ASSERT_TRUE(domains.contains("domains")) << domains.dump();
  EXPECT_EQ(domains["domains"][0]["name"], "domains/office");
  json office = Body(client_->Get("/api/domains/office"));
  EXPECT_EQ(office["width"], 24);
  EXPECT_EQ(office["builtin"], true);

  auto submitted = client_->Post("/api/jobs", kSubmit, "application/json");
  ASSERT_TRUE(submitted);
  EXPECT_EQ(submitted->status, 201) << submitted->body;
  const json job = json::parse(submitted->body);
  EXPECT_EQ(job["name"], "jobs/1");
  EXPECT_EQ(job["spec"]["totalTrials"], 400);
  const json ended = WaitForEnd(*client_, "jobs/1");
  EXPECT_EQ(ended["state"], "JOB_STATE_SUCCEEDED");
  EXPECT_EQ(ended["progress"]["trialsDone"], 400);

  json succeeded = Body(client_->Get("/api/jobs?state=succeeded"));
  ASSERT_EQ(succeeded["jobs"].size(), 1u);
  json running = Body(client_->Get("/api/jobs?state=RUNNING"));
  EXPECT_TRUE(running["jobs"].empty()) << running.dump();

  json policies = Body(client_->Get("/api/policies?domain=office"));
  ASSERT_EQ(policies["policies"].size(), 1u) << policies.dump();
  EXPECT_EQ(policies["policies"][0]["name"], "policies/job-1");
  json policy = Body(client_->Get("/api/policies/job-1"));
  EXPECT_EQ(policy["provenance"]["job"], "jobs/1");
  EXPECT_EQ(policy["greedyActions"], "");  // Only in the full view.

  json map = Body(client_->Get("/api/policies/job-1/map"));
  EXPECT_EQ(map["width"], 24);
  EXPECT_EQ(map["goals"], json::parse("[[12,15]]"));
  const std::string actions = map["greedyActions"];
  EXPECT_EQ(static_cast<int>(actions.size()), office["numStates"].get<int>());
  EXPECT_EQ(actions.find_first_not_of("NESW"), std::string::npos);
  EXPECT_TRUE(absl::StrContains(map["mapText"].get<std::string>(), "#"));
}

TEST_F(HttpApiTest, CurveIsDownsampledToMinMaxBuckets) {
  ASSERT_TRUE(client_->Post("/api/jobs", kSubmit, "application/json"));
  WaitForEnd(*client_, "jobs/1");
  json curve = Body(client_->Get("/api/jobs/1/curve?buckets=7"));
  EXPECT_EQ(curve["trials"], 400);
  EXPECT_EQ(curve["totalTrials"], 400);
  // ceil(400 / 7) = 58 trials a bucket: 7 buckets, the last one shorter.
  ASSERT_EQ(curve["buckets"].size(), 7u) << curve.dump();
  int next = 1;
  for (const json& b : curve["buckets"]) {
    EXPECT_EQ(b[0], next);
    EXPECT_LE(b[2].get<double>(), b[3].get<double>());
    next = b[1].get<int>() + 1;
  }
  EXPECT_EQ(next, 401);
  json full = Body(client_->Get("/api/jobs/1/curve?buckets=10000"));
  EXPECT_EQ(full["buckets"].size(), 400u);
}

TEST_F(HttpApiTest, CancelEndsAJob) {
  auto r = client_->Post(
      "/api/jobs",
      R"({"spec":{"domain":"domains/office","task":{"goals":[{"x":3,"y":3}]},"totalTrials":1000000}})",
      "application/json");
  ASSERT_TRUE(r);
  ASSERT_EQ(r->status, 201) << r->body;
  auto cancelled = client_->Post("/api/jobs/1/cancel", "", "application/json");
  ASSERT_TRUE(cancelled);
  EXPECT_EQ(cancelled->status, 200) << cancelled->body;
  EXPECT_EQ(WaitForEnd(*client_, "jobs/1")["state"], "JOB_STATE_CANCELLED");
  // Cancelling again: the lifecycle refuses it.
  auto again = client_->Post("/api/jobs/1/cancel", "", "application/json");
  ASSERT_TRUE(again);
  EXPECT_EQ(again->status, 409) << again->body;
}

TEST_F(HttpApiTest, BadInputIsAJsonErrorNamingTheField) {
  ExpectError(client_->Get("/api/jobs?state=bogus"), 400, "'state'");
  ExpectError(client_->Get("/api/jobs?page_size=ten"), 400, "'page_size'");
  ExpectError(client_->Get("/api/jobs?page_token=garbage"), 400, "page_token");
  ExpectError(client_->Get("/api/jobs/abc"), 400, "jobs/abc");
  ExpectError(client_->Get("/api/jobs/99"), 404, "jobs/99");
  ExpectError(client_->Get("/api/jobs/1/curve?buckets=0"), 400, "'buckets'");
  ExpectError(client_->Get("/api/domains/nope"), 404, "nope");
  ExpectError(client_->Get("/api/policies/job-1?view=huge"), 400, "'view'");
  ExpectError(client_->Get("/api/jobs/99/events"), 404, "jobs/99");
  ExpectError(client_->Get("/api/jobs?state=" + std::string(2000, 'x')), 400, "'state'");
  ExpectError(client_->Get("/api/nothing"), 404, "/api/nothing");
  ExpectError(client_->Post("/api/jobs", "", "application/json"), 400, "body");
  ExpectError(client_->Post("/api/jobs", "{not json", "application/json"), 400, "body");
  ExpectError(client_->Post("/api/jobs", R"({"spec":{"bogus":1}})", "application/json"), 400,
              "bogus");
  ExpectError(client_->Post("/api/jobs", R"({"spec":{"task":{"goals":[{"x":1,"y":1}]}}})",
                            "application/json"),
              400, "spec.domain");
  ExpectError(
      client_->Post("/api/jobs",
                    R"({"spec":{"domain":"domains/office","task":{"goals":[{"x":0,"y":0}]}}})",
                    "application/json"),
      400, "spec.task");
  // Past --http_max_body_bytes (1 MiB by default).
  ExpectError(client_->Post("/api/jobs", std::string(2 << 20, ' '), "application/json"), 413,
              "--http_max_body_bytes");
  httplib::Headers bad_resume = {{"Last-Event-ID", "x"}};
  ASSERT_TRUE(client_->Post("/api/jobs", kSubmit, "application/json"));
  ExpectError(client_->Get("/api/jobs/1/events", bad_resume), 400, "Last-Event-ID");
}

class HttpAuthTest : public ::testing::Test {
 protected:
  // The token file, written before the server (a later member) starts.
  static std::string WriteTokens(const TempDir& dir) {
    std::string path = dir.path() + "/tokens";
    std::ofstream(path) << "s3cret\n";
    return path;
  }
  HttpAuthTest() : server_({"--auth_token_file=" + WriteTokens(tokens_dir_)}) {}
  void SetUp() override {
    ASSERT_TRUE(server_.Start().ok());
    client_ = server_.Client();
  }
  TempDir tokens_dir_;
  HttpPrserver server_;
  std::unique_ptr<httplib::Client> client_;
};

TEST_F(HttpAuthTest, EveryApiRouteNeedsTheToken) {
  for (const char* path : {"/api/domains", "/api/jobs", "/api/policies", "/api/jobs/1/events"}) {
    ExpectError(client_->Get(path), 401, "Bearer");
    ExpectError(client_->Get(path, {{"Authorization", "Bearer wrong"}}), 401, "Bearer");
    ExpectError(client_->Get(absl::StrCat(path, "?access_token=wrong")), 401, "access_token");
  }
  ExpectError(client_->Post("/api/jobs", kSubmit, "application/json"), 401, "Bearer");
  auto listed = client_->Get("/api/domains", {{"Authorization", "Bearer s3cret"}});
  ASSERT_TRUE(listed);
  EXPECT_EQ(listed->status, 200) << listed->body;
  auto by_query = client_->Get("/api/domains?access_token=s3cret");
  ASSERT_TRUE(by_query);
  EXPECT_EQ(by_query->status, 200) << by_query->body;
  auto submitted =
      client_->Post("/api/jobs", {{"Authorization", "Bearer s3cret"}}, kSubmit, "application/json");
  ASSERT_TRUE(submitted);
  EXPECT_EQ(submitted->status, 201) << submitted->body;
}

TEST(HttpStartTest, RefusesAMalformedAddress) {
  TempDir dir;
  PrserverExit exit = RunPrserverToExit(
      {"--listen=127.0.0.1:0", "--db=" + dir.path() + "/db", "--http_listen=127.0.0.1:nope"},
      dir.path() + "/stderr");
  EXPECT_EQ(exit.exit_code(), 1);
  EXPECT_TRUE(absl::StrContains(exit.stderr_text, "--http_listen must be HOST:PORT"))
      << exit.stderr_text;
}

TEST_F(HttpApiTest, SimilarityMatrixOfAJobAsJson) {
  // Two learned policies, then the matrix of both.
  for (const char* goal : {R"({"x":12,"y":15})", R"({"x":18,"y":14})"}) {
    const std::string body = absl::StrCat(R"({"spec":{"domain":"domains/office","task":{"goals":[)",
                                          goal, R"(]},"totalTrials":300,"seed":3}})");
    auto r = client_->Post("/api/jobs", body, "application/json");
    ASSERT_TRUE(r);
    ASSERT_EQ(r->status, 201) << r->body;
    EXPECT_EQ(WaitForEnd(*client_, json::parse(r->body)["name"])["state"], "JOB_STATE_SUCCEEDED");
  }
  auto submitted = client_->Post(
      "/api/jobs",
      R"({"spec":{"domain":"domains/office","similarity":{"trials":20,"runs":2},"seed":4}})",
      "application/json");
  ASSERT_TRUE(submitted);
  ASSERT_EQ(submitted->status, 201) << submitted->body;
  const std::string name = json::parse(submitted->body)["name"];
  const json job = WaitForEnd(*client_, name);
  ASSERT_EQ(job["state"], "JOB_STATE_SUCCEEDED") << job.dump();
  const json m = Body(client_->Get("/api/" + name + "/similarity"));
  ASSERT_EQ(m["policies"].size(), 2u) << m.dump();
  EXPECT_EQ(m["policies"][0], "policies/job-1");
  ASSERT_EQ(m["mean"].size(), 4u);
  ASSERT_EQ(m["stddev"].size(), 4u);
  ASSERT_EQ(m["tasks"].size(), 2u);
  EXPECT_EQ(m["trials"], 20);
  EXPECT_EQ(m["runs"], 2);
  // The same numbers GetJob has.
  EXPECT_EQ(m["mean"], job["result"]["similarityMatrix"]["mean"]);
  for (const json& w : m["mean"]) {
    EXPECT_GE(w.get<double>(), 0.0);
    EXPECT_LE(w.get<double>(), 1.0);
  }

  // A task job has no matrix; unknown and malformed jobs are the usual.
  ExpectError(client_->Get("/api/jobs/1/similarity"), 409, "not a similarity job");
  ExpectError(client_->Get("/api/jobs/99/similarity"), 404, "jobs/99");
  ExpectError(client_->Get("/api/jobs/x1/similarity"), 400, "jobs/{number}");
  // A bad similarity spec names the field.
  ExpectError(client_->Post("/api/jobs",
                            R"({"spec":{"domain":"domains/office","similarity":{"trials":0}}})",
                            "application/json"),
              400, "spec.similarity.trials");
}

}  // namespace
}  // namespace policy_reuse::testing
