// What the README's grpcurl lines need, checked the way grpcurl works: every
// type is learned through reflection, nothing from the generated code (see
// reflection_client.h). Also the health service's contract and how fast a
// graceful stop ends.
#include <signal.h>
#include <sys/wait.h>

#include <chrono>
#include <thread>

#include "grpc/health/v1/health.grpc.pb.h"
#include "grpc/reflection/v1alpha/reflection.grpc.pb.h"
#include "grpcpp/generic/generic_stub.h"
#include "gtest/gtest.h"
#include "tests/service/reflection_client.h"
#include "tests/service/test_util.h"

namespace policy_reuse::testing {
namespace {

namespace health = ::grpc::health::v1;

class GrpcurlTest : public ServiceTest {};

// grpcurl -plaintext HOST list
TEST_F(GrpcurlTest, ListNamesEveryService) {
  ReflectionClient client(server_.channel());
  std::vector<std::string> services;
  ASSERT_TRUE(client.ListServices(&services).ok());
  for (const char* name : {"policyreuse.v1.PolicyReuse", "grpc.health.v1.Health",
                           "grpc.reflection.v1alpha.ServerReflection"}) {
    EXPECT_NE(std::find(services.begin(), services.end(), name), services.end()) << name;
  }
}

// grpcurl -plaintext HOST describe grpc.health.v1.Health (and list
// grpc.health.v1.Health, which needs the same resolution).
TEST_F(GrpcurlTest, DescribeResolvesTheHealthService) {
  ReflectionClient client(server_.channel());
  const grpc::Status s = client.Resolve("grpc.health.v1.Health");
  ASSERT_TRUE(s.ok()) << s.error_message();
  const auto* service = client.pool().FindServiceByName("grpc.health.v1.Health");
  ASSERT_NE(service, nullptr);
  ASSERT_NE(service->FindMethodByName("Check"), nullptr);
  ASSERT_NE(service->FindMethodByName("Watch"), nullptr);
  EXPECT_TRUE(service->FindMethodByName("Watch")->server_streaming());
  EXPECT_EQ(service->FindMethodByName("Check")->input_type()->full_name(),
            "grpc.health.v1.HealthCheckRequest");
}

// grpcurl -plaintext HOST grpc.health.v1.Health/Check
TEST_F(GrpcurlTest, HealthCheckThroughReflection) {
  ReflectionClient client(server_.channel());
  std::string json;
  grpc::Status s = client.CallUnary("grpc.health.v1.Health/Check", "{}", &json);
  ASSERT_TRUE(s.ok()) << s.error_message();
  EXPECT_NE(json.find("\"SERVING\""), std::string::npos) << json;
  s = client.CallUnary("grpc.health.v1.Health/Check", R"({"service":"policyreuse.v1.PolicyReuse"})",
                       &json);
  ASSERT_TRUE(s.ok()) << s.error_message();
  EXPECT_NE(json.find("\"SERVING\""), std::string::npos) << json;
  s = client.CallUnary("grpc.health.v1.Health/Check", R"({"service":"no.such.Service"})", &json);
  EXPECT_EQ(s.error_code(), grpc::StatusCode::NOT_FOUND);
}

// grpcurl -plaintext -d '{...}' HOST policyreuse.v1.PolicyReuse/ListDomains
TEST_F(GrpcurlTest, PolicyReuseCallThroughReflection) {
  ReflectionClient client(server_.channel());
  std::string json;
  const grpc::Status s =
      client.CallUnary("policyreuse.v1.PolicyReuse/ListDomains", R"({"pageSize":10})", &json);
  ASSERT_TRUE(s.ok()) << s.error_message();
  EXPECT_NE(json.find("\"domains/office\""), std::string::npos) << json;
  // The Timestamp came through reflection too (google/protobuf/timestamp.proto).
  EXPECT_NE(json.find("\"createTime\""), std::string::npos) << json;
}

TEST_F(GrpcurlTest, ReflectionV1IsServedToo) {
  // grpcurl >= 1.8.8 asks v1 first; a v1 stream answers list_services.
  grpc::GenericStub generic(server_.channel());
  grpc::ClientContext context;
  grpc::CompletionQueue cq;
  auto call = generic.PrepareCall(&context,
                                  "/grpc.reflection.v1.ServerReflection/ServerReflectionInfo", &cq);
  void* tag;
  bool ok;
  call->StartCall(reinterpret_cast<void*>(1));
  ASSERT_TRUE(cq.Next(&tag, &ok) && ok);
  grpc::Slice request(std::string("\x3a\x00", 2));  // list_services: ""
  grpc::ByteBuffer in(&request, 1);
  call->Write(in, reinterpret_cast<void*>(2));
  ASSERT_TRUE(cq.Next(&tag, &ok) && ok);
  grpc::ByteBuffer out;
  call->Read(&out, reinterpret_cast<void*>(3));
  ASSERT_TRUE(cq.Next(&tag, &ok) && ok) << "no v1 reflection response";
  std::vector<grpc::Slice> slices;
  ASSERT_TRUE(out.Dump(&slices).ok());
  std::string bytes;
  for (auto& s : slices) bytes.append(reinterpret_cast<const char*>(s.begin()), s.size());
  EXPECT_NE(bytes.find("policyreuse.v1.PolicyReuse"), std::string::npos);
  context.TryCancel();
  grpc::Status status;
  call->Finish(&status, reinterpret_cast<void*>(4));
  while (cq.Next(&tag, &ok) && tag != reinterpret_cast<void*>(4)) {
  }
  cq.Shutdown();
  while (cq.Next(&tag, &ok)) {
  }
}

class ShutdownTest : public ServiceTest {
 protected:
  ShutdownTest() : ServiceTest({"--shutdown_grace_seconds=30"}) {}
};

// An idle connection, an open Health/Watch and an open reflection stream
// must not hold up a graceful stop: the watch hears NOT_SERVING and ends,
// the reflection stream is cancelled, and the process exits well under the
// grace period.
TEST_F(ShutdownTest, StopsAtOnceWithIdleClientAndHealthWatch) {
  auto idle = grpc::CreateChannel(server_.address(), grpc::InsecureChannelCredentials());
  ASSERT_TRUE(idle->WaitForConnected(std::chrono::system_clock::now() + std::chrono::seconds(5)));

  // A reflection stream left open after one question, as tools may do.
  auto reflection = grpc::reflection::v1alpha::ServerReflection::NewStub(server_.channel());
  grpc::ClientContext reflection_context;
  auto question = reflection->ServerReflectionInfo(&reflection_context);
  grpc::reflection::v1alpha::ServerReflectionRequest list;
  list.set_list_services("");
  grpc::reflection::v1alpha::ServerReflectionResponse answer;
  ASSERT_TRUE(question->Write(list) && question->Read(&answer));

  auto stub = health::Health::NewStub(server_.channel());
  grpc::ClientContext context;
  health::HealthCheckRequest request;
  auto reader = stub->Watch(&context, request);
  health::HealthCheckResponse response;
  ASSERT_TRUE(reader->Read(&response));
  EXPECT_EQ(response.status(), health::HealthCheckResponse::SERVING);

  const auto start = std::chrono::steady_clock::now();
  kill(server_.pid(), SIGTERM);
  std::vector<health::HealthCheckResponse::ServingStatus> seen;
  while (reader->Read(&response)) seen.push_back(response.status());
  reader->Finish();
  ASSERT_FALSE(seen.empty());
  EXPECT_EQ(seen.back(), health::HealthCheckResponse::NOT_SERVING);
  EXPECT_EQ(server_.Stop(), 0);
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  EXPECT_LT(seconds, 2.5) << "a graceful stop with nothing to finish took " << seconds << " s";
  question->Finish();
}

TEST_F(GrpcurlTest, HealthWatchOfAnUnknownServiceSaysSo) {
  auto stub = health::Health::NewStub(server_.channel());
  grpc::ClientContext context;
  context.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(5));
  health::HealthCheckRequest request;
  request.set_service("no.such.Service");
  auto reader = stub->Watch(&context, request);
  health::HealthCheckResponse response;
  ASSERT_TRUE(reader->Read(&response));
  EXPECT_EQ(response.status(), health::HealthCheckResponse::SERVICE_UNKNOWN);
  context.TryCancel();
  reader->Finish();
}

}  // namespace
}  // namespace policy_reuse::testing
