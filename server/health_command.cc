#include "server/health_command.h"

#include <chrono>
#include <cstdio>
#include <string>

#include "absl/strings/match.h"
#include "absl/strings/numbers.h"
#include "grpc/health/v1/health.grpc.pb.h"
#include "grpcpp/grpcpp.h"

namespace policy_reuse::server {

namespace {

constexpr char kUsage[] =
    "usage: prserver health [--address=HOST:PORT] [--service=NAME] [--timeout=SECONDS]\n"
    "Exits 0 when the prserver at --address (127.0.0.1:50051) reports --service (\"\", the\n"
    "whole server) SERVING within --timeout (3) seconds, 1 otherwise.\n";

}  // namespace

int RunHealthCommand(int argc, char** argv) {
  std::string address = "127.0.0.1:50051";
  std::string service;
  double timeout_seconds = 3;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    if (arg == "--help" || arg == "-h") {
      std::fputs(kUsage, stdout);
      return 0;
    }
    if (absl::StartsWith(arg, "--address=")) {
      address = arg.substr(10);
    } else if (absl::StartsWith(arg, "--service=")) {
      service = arg.substr(10);
    } else if (!absl::StartsWith(arg, "--timeout=") ||
               !absl::SimpleAtod(arg.substr(10), &timeout_seconds) || timeout_seconds <= 0) {
      std::fprintf(stderr, "prserver health: bad argument '%s'\n%s", arg.substr(0, 64).c_str(),
                   kUsage);
      return 2;
    }
  }
  auto stub = grpc::health::v1::Health::NewStub(
      grpc::CreateChannel(address, grpc::InsecureChannelCredentials()));
  grpc::ClientContext context;
  context.set_deadline(std::chrono::system_clock::now() +
                       std::chrono::milliseconds(static_cast<int64_t>(timeout_seconds * 1000)));
  grpc::health::v1::HealthCheckRequest request;
  request.set_service(service);
  grpc::health::v1::HealthCheckResponse response;
  const grpc::Status status = stub->Check(&context, request, &response);
  if (!status.ok()) {
    std::fprintf(stderr, "prserver health: %s: %s\n", address.c_str(),
                 status.error_message().c_str());
    return 1;
  }
  const std::string state =
      grpc::health::v1::HealthCheckResponse::ServingStatus_Name(response.status());
  std::printf("%s %s\n", address.c_str(), state.c_str());
  return response.status() == grpc::health::v1::HealthCheckResponse::SERVING ? 0 : 1;
}

}  // namespace policy_reuse::server
