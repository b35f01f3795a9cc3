// prserver: the Policy Reuse service.
//
// Serves the policyreuse.v1 API with server reflection and the standard
// health service on. SIGINT/SIGTERM shut down gracefully: health turns
// NOT_SERVING, watch streams end with UNAVAILABLE (and where to resume),
// running jobs stop at their next trial and are resumed by the next start.
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <string>
#include <thread>

#include "absl/flags/flag.h"
#include "absl/flags/parse.h"
#include "absl/flags/usage.h"
#include "absl/strings/str_cat.h"
#include "absl/synchronization/mutex.h"
#include "absl/time/clock.h"
#include "grpcpp/ext/proto_server_reflection_plugin.h"
#include "grpcpp/grpcpp.h"
#include "grpcpp/health_check_service_interface.h"
#include "server/job_stream.h"
#include "server/log.h"
#include "server/scheduler.h"
#include "server/service.h"
#include "server/store.h"

ABSL_FLAG(std::string, listen, "127.0.0.1:50051",
          "Address to serve on; port 0 picks a free port (see --port_file).");
ABSL_FLAG(std::string, db, "data/policy-reuse.db",
          "SQLite file of the policy library and the jobs; created if missing.");
ABSL_FLAG(int, workers, 0, "Threads that run jobs; 0 means one per core.");
ABSL_FLAG(int, queue_limit, 1000, "Most jobs queued or running at once.");
ABSL_FLAG(std::string, log_level, "info", "debug, info, warning or error.");
ABSL_FLAG(std::string, port_file, "", "If set, write the port served on to this file.");
ABSL_FLAG(std::string, auth_token, "",
          "If set, every call must carry 'authorization: Bearer <token>'. Also read from "
          "PRSERVER_TOKEN.");
ABSL_FLAG(std::string, tls_cert, "", "PEM certificate chain; with --tls_key, serve TLS.");
ABSL_FLAG(std::string, tls_key, "", "PEM private key for --tls_cert.");
ABSL_FLAG(int, max_message_bytes, 16 << 20, "Largest request or response message.");
ABSL_FLAG(int, shutdown_grace_seconds, 5, "How long open calls get to finish on shutdown.");
ABSL_FLAG(int, checkpoint_trials, policy_reuse::server::RunnerOptions{}.checkpoint_trials,
          "A running job stores a checkpoint at most this many trials after the last one.");
ABSL_FLAG(absl::Duration, checkpoint_interval,
          policy_reuse::server::RunnerOptions{}.checkpoint_interval,
          "... or at most this long after it (e.g. 10s).");

namespace {

using namespace policy_reuse::server;  // NOLINT: a main file.

std::string ReadFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

int Fail(const std::string& message) {
  std::fprintf(stderr, "prserver: %s\n", message.c_str());
  return 1;
}

}  // namespace

int main(int argc, char** argv) {
  absl::SetProgramUsageMessage("prserver: the Policy Reuse gRPC service. Flags: --helpfull.");
  absl::ParseCommandLine(argc, argv);
  // Debian builds Abseil without NDEBUG, which leaves Mutex deadlock
  // detection on: a global lock and graph walk on every acquisition.
  absl::SetMutexDeadlockDetectionMode(absl::OnDeadlockCycle::kIgnore);
  if (!SetLogLevel(absl::GetFlag(FLAGS_log_level))) {
    return Fail("--log_level must be debug, info, warning or error");
  }
  const int workers = absl::GetFlag(FLAGS_workers) > 0
                          ? absl::GetFlag(FLAGS_workers)
                          : std::max(1u, std::thread::hardware_concurrency());
  if (absl::GetFlag(FLAGS_queue_limit) < 1) return Fail("--queue_limit must be at least 1");
  std::string token = absl::GetFlag(FLAGS_auth_token);
  if (token.empty() && std::getenv("PRSERVER_TOKEN") != nullptr)
    token = std::getenv("PRSERVER_TOKEN");

  // Signals go to a waiting thread, never interrupting a worker mid-write.
  sigset_t signals;
  sigemptyset(&signals);
  sigaddset(&signals, SIGINT);
  sigaddset(&signals, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &signals, nullptr);

  const std::string db_path = absl::GetFlag(FLAGS_db);
  const std::filesystem::path parent = std::filesystem::path(db_path).parent_path();
  std::error_code ec;
  if (!parent.empty()) std::filesystem::create_directories(parent, ec);
  auto store = Store::Open(db_path);
  if (!store.ok()) return Fail(std::string(store.status().message()));

  StreamRegistry streams;
  SchedulerOptions scheduling;
  scheduling.workers = workers;
  scheduling.queue_limit = absl::GetFlag(FLAGS_queue_limit);
  scheduling.runner.checkpoint_trials = absl::GetFlag(FLAGS_checkpoint_trials);
  scheduling.runner.checkpoint_interval = absl::GetFlag(FLAGS_checkpoint_interval);
  if (scheduling.runner.checkpoint_trials < 1)
    return Fail("--checkpoint_trials must be at least 1");
  Scheduler scheduler(**store, streams, scheduling);
  // Interrupted jobs are re-queued and the queue loaded before any RPC is
  // served, so no submission can race the recovery.
  if (auto s = scheduler.Start(); !s.ok()) return Fail(std::string(s.message()));
  PolicyReuseService service(**store, scheduler, streams, {token});

  grpc::EnableDefaultHealthCheckService(true);
  grpc::reflection::InitProtoReflectionServerBuilderPlugin();
  grpc::ServerBuilder builder;
  std::shared_ptr<grpc::ServerCredentials> credentials = grpc::InsecureServerCredentials();
  if (!absl::GetFlag(FLAGS_tls_cert).empty() || !absl::GetFlag(FLAGS_tls_key).empty()) {
    grpc::SslServerCredentialsOptions tls;
    tls.pem_key_cert_pairs.push_back(
        {ReadFile(absl::GetFlag(FLAGS_tls_key)), ReadFile(absl::GetFlag(FLAGS_tls_cert))});
    if (tls.pem_key_cert_pairs[0].private_key.empty() ||
        tls.pem_key_cert_pairs[0].cert_chain.empty()) {
      return Fail("--tls_cert and --tls_key must both name readable PEM files");
    }
    credentials = grpc::SslServerCredentials(tls);
  }
  int port = 0;
  builder.AddListeningPort(absl::GetFlag(FLAGS_listen), credentials, &port);
  builder.SetMaxReceiveMessageSize(absl::GetFlag(FLAGS_max_message_bytes));
  builder.SetMaxSendMessageSize(absl::GetFlag(FLAGS_max_message_bytes));
  builder.RegisterService(&service);
  std::unique_ptr<grpc::Server> server = builder.BuildAndStart();
  if (server == nullptr || port == 0) {
    return Fail(absl::StrCat("cannot listen on ", absl::GetFlag(FLAGS_listen)));
  }
  server->GetHealthCheckService()->SetServingStatus(true);

  const std::string host =
      absl::GetFlag(FLAGS_listen).substr(0, absl::GetFlag(FLAGS_listen).rfind(':'));
  if (!absl::GetFlag(FLAGS_port_file).empty()) {
    const std::string tmp = absl::GetFlag(FLAGS_port_file) + ".tmp";
    std::ofstream(tmp) << port << "\n";
    std::filesystem::rename(tmp, absl::GetFlag(FLAGS_port_file), ec);
  }
  std::printf("prserver listening on %s:%d (database %s, %d workers)\n", host.c_str(), port,
              db_path.c_str(), workers);
  std::fflush(stdout);

  int signal_number = 0;
  sigwait(&signals, &signal_number);
  LogInfo(absl::StrCat("signal ", signal_number, ": shutting down"));
  server->GetHealthCheckService()->SetServingStatus(false);
  service.BeginShutdown();
  scheduler.Shutdown();
  server->Shutdown(std::chrono::system_clock::now() +
                   std::chrono::seconds(absl::GetFlag(FLAGS_shutdown_grace_seconds)));
  LogInfo("stopped");
  return 0;
}
