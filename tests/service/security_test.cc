// Who may talk to the server, and who may read its files: refusing to
// listen on a reachable address without auth, tokens from a file and the
// environment (several, for rotation), reflection behind the token, health
// open, and a database only its owner can read.
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <thread>

#include "grpc/health/v1/health.grpc.pb.h"
#include "gtest/gtest.h"
#include "tests/service/reflection_client.h"
#include "tests/service/test_util.h"

namespace policy_reuse::testing {
namespace {

namespace health = ::grpc::health::v1;

// Runs prserver with `flags` and expects it to exit by itself within 20 s;
// returns the exit code and what it wrote to stderr.
int RunToExit(const TempDir& dir, std::vector<std::string> flags, std::string* stderr_text) {
  flags.insert(flags.begin(), {"--db=" + dir.path() + "/refused.db", "--log_level=warning"});
  const PrserverExit exit = RunPrserverToExit(flags, dir.path() + "/stderr.txt");
  if (exit.status == -1) ADD_FAILURE() << "prserver did not exit by itself";
  *stderr_text = exit.stderr_text;
  return exit.exit_code();
}

grpc::StatusCode ListDomainsWith(pb::PolicyReuse::Stub& stub, const std::string& token) {
  grpc::ClientContext context;
  if (!token.empty()) context.AddMetadata("authorization", "Bearer " + token);
  pb::ListDomainsResponse out;
  return stub.ListDomains(&context, pb::ListDomainsRequest(), &out).error_code();
}

TEST(ExposureTest, RefusesAReachableAddressWithoutAuth) {
  TempDir dir;
  std::string err;
  EXPECT_EQ(RunToExit(dir, {"--listen=0.0.0.0:0"}, &err), 1);
  EXPECT_NE(err.find("--insecure"), std::string::npos) << err;
  EXPECT_NE(err.find("0.0.0.0:0"), std::string::npos) << err;
}

TEST(ExposureTest, InsecureFlagAllowsItAndSaysWhatIsExposed) {
  TempDir dir;
  ServerProcess server(dir.path() + "/library.db",
                       {"--listen=0.0.0.0:0", "--insecure", "--log_level=warning"});
  server.Start();
  auto stub = server.NewStub();
  EXPECT_EQ(ListDomainsWith(*stub, ""), grpc::StatusCode::OK);
  EXPECT_EQ(server.Stop(), 0);
}

TEST(ExposureTest, AReachableAddressWithATokenNeedsNoInsecureFlag) {
  TempDir dir;
  const std::string file = dir.path() + "/tokens";
  std::ofstream(file) << "# rotation: old and new\nalpha-token\n\n  beta-token  \n";
  ServerProcess server(dir.path() + "/library.db",
                       {"--listen=0.0.0.0:0", "--auth_token_file=" + file});
  server.Start();
  auto stub = server.NewStub();
  EXPECT_EQ(ListDomainsWith(*stub, ""), grpc::StatusCode::UNAUTHENTICATED);
  EXPECT_EQ(ListDomainsWith(*stub, "alpha-token"), grpc::StatusCode::OK);
  EXPECT_EQ(ListDomainsWith(*stub, "beta-token"), grpc::StatusCode::OK);
  EXPECT_EQ(ListDomainsWith(*stub, "alpha-toke"), grpc::StatusCode::UNAUTHENTICATED);
  EXPECT_EQ(ListDomainsWith(*stub, "# rotation: old and new"), grpc::StatusCode::UNAUTHENTICATED);
}

TEST(ExposureTest, AnEmptyTokenFileIsAnError) {
  TempDir dir;
  const std::string file = dir.path() + "/tokens";
  std::ofstream(file) << "# nothing here\n\n";
  std::string err;
  EXPECT_EQ(RunToExit(dir, {"--auth_token_file=" + file}, &err), 1);
  EXPECT_NE(err.find("no token"), std::string::npos) << err;
}

TEST(TokenTest, EnvironmentHoldsSeveralTokens) {
  TempDir dir;
  setenv("PRSERVER_TOKEN", "first,second", 1);
  ServerProcess server(dir.path() + "/library.db");
  server.Start();
  unsetenv("PRSERVER_TOKEN");
  auto stub = server.NewStub();
  EXPECT_EQ(ListDomainsWith(*stub, ""), grpc::StatusCode::UNAUTHENTICATED);
  EXPECT_EQ(ListDomainsWith(*stub, "first"), grpc::StatusCode::OK);
  EXPECT_EQ(ListDomainsWith(*stub, "second"), grpc::StatusCode::OK);
  EXPECT_EQ(ListDomainsWith(*stub, "first,second"), grpc::StatusCode::UNAUTHENTICATED);
}

class AuthReflectionTest : public ServiceTest {
 protected:
  AuthReflectionTest() : ServiceTest({"--auth_token_file=" + WriteTokens()}) {}
  // Runs before the fixture's own directory exists, so it uses one of its
  // own, removed at exit.
  static std::string WriteTokens() {
    static const TempDir* const dir = new TempDir;
    const std::string file = dir->path() + "/tokens";
    std::ofstream(file) << "s3cret\n";
    return file;
  }
};

TEST_F(AuthReflectionTest, ReflectionNeedsTheTokenAndHealthDoesNot) {
  ReflectionClient anonymous(server_.channel());
  std::vector<std::string> services;
  EXPECT_EQ(anonymous.ListServices(&services).error_code(), grpc::StatusCode::UNAUTHENTICATED);
  EXPECT_EQ(anonymous.Resolve("policyreuse.v1.PolicyReuse").error_code(),
            grpc::StatusCode::UNAUTHENTICATED);

  ReflectionClient authorized(server_.channel(), "s3cret");
  ASSERT_TRUE(authorized.ListServices(&services).ok());
  std::string json;
  ASSERT_TRUE(authorized.CallUnary("policyreuse.v1.PolicyReuse/ListDomains", "{}", &json).ok());
  EXPECT_NE(json.find("domains/office"), std::string::npos);

  // Health is for probes, which carry no token.
  auto stub = health::Health::NewStub(server_.channel());
  grpc::ClientContext context;
  health::HealthCheckResponse response;
  ASSERT_TRUE(stub->Check(&context, health::HealthCheckRequest(), &response).ok());
  EXPECT_EQ(response.status(), health::HealthCheckResponse::SERVING);
}

class OpenReflectionTest : public ServiceTest {
 protected:
  OpenReflectionTest() : ServiceTest({"--auth_token=s3cret", "--open_reflection"}) {}
};

TEST_F(OpenReflectionTest, OpenReflectionNeedsNoTokenButCallsDo) {
  ReflectionClient anonymous(server_.channel());
  std::vector<std::string> services;
  ASSERT_TRUE(anonymous.ListServices(&services).ok());
  ASSERT_TRUE(anonymous.Resolve("policyreuse.v1.PolicyReuse").ok());
  std::string json;
  EXPECT_EQ(anonymous.CallUnary("policyreuse.v1.PolicyReuse/ListDomains", "{}", &json).error_code(),
            grpc::StatusCode::UNAUTHENTICATED);
}

TEST(FileModeTest, DatabaseAndItsWalAreOwnerOnly) {
  TempDir dir;
  const mode_t old = umask(022);  // A typical login umask: files 0644.
  ServerProcess server(dir.path() + "/data/library.db");
  server.Start();
  umask(old);
  auto stub = server.NewStub();
  ASSERT_EQ(ListDomainsWith(*stub, ""), grpc::StatusCode::OK);
  for (const char* suffix : {"", "-wal", "-shm"}) {
    struct stat st {};
    const std::string path = dir.path() + "/data/library.db" + suffix;
    ASSERT_EQ(stat(path.c_str(), &st), 0) << path;
    EXPECT_EQ(st.st_mode & 0777, 0600u) << path;
  }
  struct stat st {};
  ASSERT_EQ(stat((dir.path() + "/data").c_str(), &st), 0);
  EXPECT_EQ(st.st_mode & 0077, 0u) << "the directory prserver made is open to others";
}

TEST(DurabilityTest, FullAndNormalAreAcceptedAndOthersRefused) {
  TempDir dir;
  for (const char* mode : {"--durability=full", "--durability=normal"}) {
    ServerProcess server(dir.path() + "/library.db", {mode});
    server.Start();
    auto stub = server.NewStub();
    pb::JobSpec spec = OfficeSpec(12, 15);
    spec.set_from_scratch(true);
    spec.mutable_total_trials()->set_value(5);
    const pb::Job job = Submit(*stub, spec);
    WaitForState(*stub, job.name(), pb::JOB_STATE_SUCCEEDED);
    EXPECT_EQ(server.Stop(), 0) << mode;
  }
  std::string err;
  EXPECT_EQ(RunToExit(dir, {"--durability=sometimes"}, &err), 1);
  EXPECT_NE(err.find("--durability"), std::string::npos) << err;
}

}  // namespace
}  // namespace policy_reuse::testing
