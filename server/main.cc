// prserver: the Policy Reuse service.
//
// Serves the policyreuse.v1 API with server reflection (v1 and v1alpha) and
// the standard health service. SIGINT/SIGTERM shut down gracefully: health
// turns NOT_SERVING, watch streams end with UNAVAILABLE (and where to
// resume), running jobs stop at their next trial and are resumed by the
// next start.
//
// `prserver copy --from=DB --to=DB` moves a library between databases
// instead (server/copy_command.h); `prserver health` probes a running one
// (server/health_command.h).
#include <sys/stat.h>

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
#include "grpcpp/grpcpp.h"
#include "grpcpp/health_check_service_interface.h"
#include "server/auth.h"
#include "server/call_tracker.h"
#include "server/copy_command.h"
#include "server/health_command.h"
#include "server/health_service.h"
#include "server/http/http_server.h"
#include "server/idle_streams.h"
#include "server/job_stream.h"
#include "server/log.h"
#include "server/parse_error_interceptor.h"
#include "server/postgres_store.h"
#include "server/reflection_service.h"
#include "server/scheduler.h"
#include "server/service.h"
#include "server/sqlite.h"
#include "server/store.h"
#include "server/validation.h"
#include "server/watcher_limits.h"

ABSL_FLAG(std::string, listen, "127.0.0.1:50051",
          "Address to serve on; port 0 picks a free port (see --port_file).");
ABSL_FLAG(std::string, db, "data/policy-reuse.db",
          "Where the policy library and the jobs live: a SQLite file (created if missing), or a "
          "PostgreSQL database as a libpq URI postgresql://user@host:port/dbname. The password "
          "comes from PGPASSFILE or PGPASSWORD, never from the URI.");
ABSL_FLAG(int, workers, 0, "Threads that run jobs; 0 means one per core.");
ABSL_FLAG(int, queue_limit, 1000, "Most jobs queued or running at once.");
ABSL_FLAG(std::string, log_level, "info", "debug, info, warning or error.");
ABSL_FLAG(std::string, port_file, "", "If set, write the port served on to this file.");
ABSL_FLAG(std::string, auth_token_file, "",
          "File of bearer tokens, one per line ('#' comments); every call must carry "
          "'authorization: Bearer <token>' with one of them. Tokens are also read from "
          "PRSERVER_TOKEN (comma-separated). Several tokens allow rotation.");
ABSL_FLAG(std::string, auth_token, "",
          "A bearer token on the command line. Deprecated: any local user can read it in `ps`; "
          "use --auth_token_file or PRSERVER_TOKEN.");
ABSL_FLAG(bool, insecure, false,
          "Allow listening on a non-loopback address with no auth token: anyone who can reach "
          "the port can then read, change and delete everything.");
ABSL_FLAG(bool, open_reflection, false,
          "With auth on, serve reflection without a token too (health is always open).");
ABSL_FLAG(std::string, durability, "normal",
          "normal: a committed write survives a crash of prserver, not of the machine "
          "(SQLite synchronous=NORMAL). full: it survives power loss too "
          "(synchronous=FULL, an fsync per commit). With PostgreSQL, normal keeps the "
          "database's synchronous_commit and full sets it on.");
ABSL_FLAG(int, sqlite_readers, policy_reuse::server::StoreOptions{}.max_readers,
          "Most SQLite reader connections open at once.");
ABSL_FLAG(int, pg_connections, policy_reuse::server::PostgresOptions{}.max_connections,
          "Most PostgreSQL connections open at once (with --db=postgresql://...).");
ABSL_FLAG(int, max_watchers_per_job, policy_reuse::server::kDefaultMaxWatchersPerJob,
          "Most open WatchJob streams per job.");
ABSL_FLAG(int, max_watchers, policy_reuse::server::kDefaultMaxWatchers,
          "Most open WatchJob streams in total.");
ABSL_FLAG(int, max_goals, policy_reuse::server::kDefaultMaxGoals, "Most goal cells per task.");
ABSL_FLAG(int64_t, max_job_memory_bytes, policy_reuse::server::kDefaultMaxJobMemoryBytes,
          "SubmitTask refuses a job whose estimated memory ((candidates + 4) x Q table size) "
          "exceeds this.");
ABSL_FLAG(int, max_similarity_policies, policy_reuse::server::kDefaultMaxSimilarityPolicies,
          "Most policies of one similarity-matrix job (JobSpec.similarity): n x n entries.");
ABSL_FLAG(std::string, tls_cert, "", "PEM certificate chain; with --tls_key, serve TLS.");
ABSL_FLAG(std::string, tls_key, "", "PEM private key for --tls_cert.");
ABSL_FLAG(int, max_message_bytes, policy_reuse::server::kDefaultMaxMessageBytes,
          "Largest request or response message (also each message of an ImportPolicy stream).");
ABSL_FLAG(int64_t, max_import_bytes, policy_reuse::server::kDefaultMaxImportBytes,
          "Most Q table bytes one ImportPolicy stream may send in all; the server buffers them "
          "until the stream ends.");
ABSL_FLAG(int, max_concurrent_imports, policy_reuse::server::kDefaultMaxConcurrentImports,
          "Most ImportPolicy streams open at once (each buffers up to --max_import_bytes).");
ABSL_FLAG(int, max_rpc_threads, 64,
          "Most threads serving the synchronous methods (all but the watches, which hold "
          "none); calls beyond them get RESOURCE_EXHAUSTED.");
ABSL_FLAG(int, stream_threads, policy_reuse::server::ServiceOptions{}.stream_threads,
          "Threads that read events back from the database for watchers.");
ABSL_FLAG(int, stream_nice, policy_reuse::server::ServiceOptions{}.stream_nice,
          "Nice value (0-19) of the threads serving watchers, so that watchers that cannot "
          "keep up fall behind instead of slowing the jobs; 0 runs them like the rest.");
ABSL_FLAG(int, worker_nice, policy_reuse::server::SchedulerOptions{}.worker_nice,
          "Nice value (0-19) of the threads that run jobs, so that calls are answered first on a "
          "busy machine; 0 runs them like the rest.");
ABSL_FLAG(int, shutdown_grace_seconds, 5, "How long open calls get to finish on shutdown.");
ABSL_FLAG(std::string, http_listen, "",
          "If set (HOST:PORT; port 0 picks one, see --http_port_file), also serve the web "
          "dashboard and its JSON and Server-Sent Events API over HTTP there.");
ABSL_FLAG(std::string, http_port_file, "", "If set, write the HTTP port served on to this file.");
ABSL_FLAG(std::string, http_static_dir, "",
          "Directory of the dashboard's files; empty: the build's web/ directory (build/web/dist), "
          "if it exists; 'none': serve only the /api routes.");
ABSL_FLAG(int, http_max_sse_connections, 32,
          "Most open /api/jobs/{n}/events streams; each holds one HTTP thread.");
ABSL_FLAG(int64_t, http_max_body_bytes, 1 << 20, "Largest HTTP request body.");
ABSL_FLAG(double, lease_seconds, absl::ToDoubleSeconds(policy_reuse::server::kDefaultLease),
          "PostgreSQL replicas: how long a replica's claim on a running job holds without a "
          "renewal (its heartbeat renews it every third of this); a replica that dies loses its "
          "jobs to the others this long after its last renewal.");
ABSL_FLAG(double, pg_retry_seconds,
          absl::ToDoubleSeconds(policy_reuse::server::PostgresOptions{}.retry_window),
          "PostgreSQL: how long a transaction is tried again while the database cannot be "
          "reached (a restart) before the call fails UNAVAILABLE.");
ABSL_FLAG(int, events_behind, policy_reuse::server::EventSinkOptions{}.max_batches_behind,
          "Batches of a job's events that a thread of its own may still be storing while the "
          "job runs on; 0: the job's thread stores them itself.");
ABSL_FLAG(int, checkpoint_trials, policy_reuse::server::RunnerOptions{}.checkpoint_trials,
          "A running job stores a checkpoint at most this many trials after the last one.");
ABSL_FLAG(int64_t, policy_cache_bytes, policy_reuse::server::kDefaultPolicyCacheBytes,
          "Most bytes of decoded policy tables kept for the jobs that reuse them; 0 keeps none.");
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
  if (argc >= 2 && std::string(argv[1]) == "copy") return RunCopyCommand(argc - 1, argv + 1);
  if (argc >= 2 && std::string(argv[1]) == "health") return RunHealthCommand(argc - 1, argv + 1);
  absl::SetProgramUsageMessage(
      "prserver: the Policy Reuse gRPC service. Flags: --helpfull. Moving a library: prserver copy "
      "--help.");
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
  for (const auto& [name, value] :
       {std::pair{"--max_watchers_per_job", absl::GetFlag(FLAGS_max_watchers_per_job)},
        std::pair{"--max_watchers", absl::GetFlag(FLAGS_max_watchers)},
        std::pair{"--max_goals", absl::GetFlag(FLAGS_max_goals)},
        std::pair{"--max_similarity_policies", absl::GetFlag(FLAGS_max_similarity_policies)},
        std::pair{"--max_concurrent_imports", absl::GetFlag(FLAGS_max_concurrent_imports)}}) {
    if (value < 1) return Fail(absl::StrCat(name, " must be at least 1"));
  }
  if (absl::GetFlag(FLAGS_max_message_bytes) < 4096) {
    return Fail("--max_message_bytes must be at least 4096");
  }
  if (absl::GetFlag(FLAGS_max_import_bytes) < 1)
    return Fail("--max_import_bytes must be at least 1");
  StoreOptions store_options;
  store_options.max_readers = absl::GetFlag(FLAGS_sqlite_readers);
  if (store_options.max_readers < 1) return Fail("--sqlite_readers must be at least 1");
  store_options.postgres.max_connections = absl::GetFlag(FLAGS_pg_connections);
  const double lease_seconds = absl::GetFlag(FLAGS_lease_seconds);
  if (!(lease_seconds >= 0.3 && lease_seconds <= 86400)) {
    return Fail("--lease_seconds must be between 0.3 and 86400");
  }
  store_options.lease = absl::Seconds(lease_seconds);
  const double retry_seconds = absl::GetFlag(FLAGS_pg_retry_seconds);
  if (!(retry_seconds >= 0 && retry_seconds <= 3600)) {
    return Fail("--pg_retry_seconds must be between 0 and 3600");
  }
  store_options.postgres.retry_window = absl::Seconds(retry_seconds);
  if (store_options.postgres.max_connections < 1)
    return Fail("--pg_connections must be at least 1");
  if (absl::GetFlag(FLAGS_durability) == "full") {
    store_options.sqlite.synchronous = SqliteOptions::Synchronous::kFull;
    store_options.postgres.synchronous_commit = true;
  } else if (absl::GetFlag(FLAGS_durability) != "normal") {
    return Fail("--durability must be normal or full");
  }
  const char* env_tokens = std::getenv("PRSERVER_TOKEN");
  auto tokens = LoadTokens(absl::GetFlag(FLAGS_auth_token), absl::GetFlag(FLAGS_auth_token_file),
                           env_tokens == nullptr ? "" : env_tokens);
  if (!tokens.ok()) return Fail(std::string(tokens.status().message()));
  if (!absl::GetFlag(FLAGS_auth_token).empty()) {
    LogWarning(
        "--auth_token is visible to every local user in `ps`; use --auth_token_file or "
        "PRSERVER_TOKEN");
  }
  const Authenticator auth(*std::move(tokens));
  const std::string listen = absl::GetFlag(FLAGS_listen);
  if (!IsLoopbackAddress(listen) && !auth.enabled()) {
    if (!absl::GetFlag(FLAGS_insecure)) {
      return Fail(absl::StrCat(
          "refusing to listen on ", listen,
          ", which other machines can reach, with no auth token: set --auth_token_file or "
          "PRSERVER_TOKEN, or pass --insecure to expose the whole API without authentication"));
    }
    LogWarning(absl::StrCat("--insecure: ", listen,
                            " serves the whole API (read, change, delete every domain, policy "
                            "and job) to anyone who can reach it, without authentication"));
  }

  // Signals go to a waiting thread, never interrupting a worker mid-write.
  sigset_t signals;
  sigemptyset(&signals);
  sigaddset(&signals, SIGINT);
  sigaddset(&signals, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &signals, nullptr);

  const std::string db = absl::GetFlag(FLAGS_db);
  std::string db_name = db;  // As messages show it.
  std::error_code ec;
  // The database, its -wal and -shm files and any directory made here are
  // for this user only: the library and every job are in them.
  umask(077);
  if (IsPostgresUri(db)) {
    auto display = PostgresDisplayName(db);
    if (!display.ok()) return Fail(std::string(display.status().message()));
    db_name = *display;
  } else if (const std::filesystem::path parent = std::filesystem::path(db).parent_path();
             !parent.empty()) {
    std::filesystem::create_directories(parent, ec);
  }
  auto store = Store::Open(db, store_options);
  if (!store.ok()) return Fail(std::string(store.status().message()));

  StreamRegistry streams;
  SchedulerOptions scheduling;
  scheduling.workers = workers;
  scheduling.queue_limit = absl::GetFlag(FLAGS_queue_limit);
  scheduling.worker_nice = absl::GetFlag(FLAGS_worker_nice);
  scheduling.lease = store_options.lease;
  if (scheduling.worker_nice < 0 || scheduling.worker_nice > 19)
    return Fail("--worker_nice must be between 0 and 19");
  scheduling.runner.checkpoint_trials = absl::GetFlag(FLAGS_checkpoint_trials);
  scheduling.runner.events.max_batches_behind = absl::GetFlag(FLAGS_events_behind);
  if (scheduling.runner.events.max_batches_behind < 0)
    return Fail("--events_behind must be at least 0");
  scheduling.runner.checkpoint_interval = absl::GetFlag(FLAGS_checkpoint_interval);
  scheduling.runner.policy_cache_bytes = absl::GetFlag(FLAGS_policy_cache_bytes);
  if (scheduling.runner.checkpoint_trials < 1)
    return Fail("--checkpoint_trials must be at least 1");
  if (scheduling.runner.policy_cache_bytes < 0)
    return Fail("--policy_cache_bytes must be at least 0");
  Scheduler scheduler(**store, streams, scheduling);
  // Interrupted jobs are re-queued and the queue loaded before any RPC is
  // served, so no submission can race the recovery.
  if (auto s = scheduler.Start(); !s.ok()) return Fail(std::string(s.message()));
  ServiceOptions options;
  options.auth = &auth;
  options.library.max_message_bytes = absl::GetFlag(FLAGS_max_message_bytes);
  options.library.max_import_bytes = absl::GetFlag(FLAGS_max_import_bytes);
  options.library.max_concurrent_imports = absl::GetFlag(FLAGS_max_concurrent_imports);
  options.library.max_goals = absl::GetFlag(FLAGS_max_goals);
  options.jobs.max_message_bytes = options.library.max_message_bytes;
  options.jobs.limits.max_goals = options.library.max_goals;
  options.jobs.limits.max_job_memory_bytes = absl::GetFlag(FLAGS_max_job_memory_bytes);
  options.jobs.limits.max_similarity_policies = absl::GetFlag(FLAGS_max_similarity_policies);
  options.max_watchers_per_job = absl::GetFlag(FLAGS_max_watchers_per_job);
  options.max_watchers = absl::GetFlag(FLAGS_max_watchers);
  options.stream_threads = absl::GetFlag(FLAGS_stream_threads);
  options.stream_nice = absl::GetFlag(FLAGS_stream_nice);
  if (options.stream_nice < 0 || options.stream_nice > 19)
    return Fail("--stream_nice must be between 0 and 19");
  if (options.stream_threads < 1) return Fail("--stream_threads must be at least 1");
  if (absl::GetFlag(FLAGS_max_rpc_threads) < 4) return Fail("--max_rpc_threads must be at least 4");
  PolicyReuseService service(**store, scheduler, streams, options);

  const std::string api = pb::PolicyReuse::service_full_name();
  HealthService health({api});
  ReflectionOptions reflection;
  reflection.services = {api, grpc::health::v1::Health::service_full_name(),
                         grpc::reflection::v1::ServerReflection::service_full_name(),
                         grpc::reflection::v1alpha::ServerReflection::service_full_name()};
  if (!absl::GetFlag(FLAGS_open_reflection)) reflection.auth = &auth;
  IdleStreams idle_streams;
  reflection.idle_streams = &idle_streams;
  ReflectionV1Service reflection_v1(reflection);
  ReflectionV1AlphaService reflection_v1alpha(reflection);

  // Ours is served instead (see health_service.h).
  grpc::EnableDefaultHealthCheckService(false);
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
  grpc::ResourceQuota quota("prserver");
  quota.SetMaxThreads(absl::GetFlag(FLAGS_max_rpc_threads));
  builder.SetResourceQuota(quota);
  builder.RegisterService(&service);
  builder.RegisterService(&health);
  builder.RegisterService(&reflection_v1);
  builder.RegisterService(&reflection_v1alpha);
  std::vector<std::unique_ptr<grpc::experimental::ServerInterceptorFactoryInterface>> interceptors;
  interceptors.push_back(std::make_unique<ParseErrorInterceptorFactory>());
  auto tracker = std::make_unique<CallTracker>();
  CallTracker* const calls = tracker.get();  // Owned by the server from here on.
  interceptors.push_back(std::move(tracker));
  builder.experimental().SetInterceptorCreators(std::move(interceptors));
  std::unique_ptr<grpc::Server> server = builder.BuildAndStart();
  if (server == nullptr || port == 0) {
    return Fail(absl::StrCat("cannot listen on ", absl::GetFlag(FLAGS_listen)));
  }

  // The HTTP face calls the same operations as the gRPC one.
  Library http_library(**store, options.library);
  Jobs http_jobs(**store, scheduler, options.jobs);
  std::unique_ptr<http::HttpServer> http_server;
  if (!absl::GetFlag(FLAGS_http_listen).empty()) {
    const std::string http_listen = absl::GetFlag(FLAGS_http_listen);
    if (!IsLoopbackAddress(http_listen) && !auth.enabled() && !absl::GetFlag(FLAGS_insecure)) {
      return Fail(absl::StrCat("refusing --http_listen=", http_listen,
                               ", which other machines can reach, with no auth token (see "
                               "--insecure)"));
    }
    http::HttpOptions http_options;
    http_options.auth = &auth;
    http_options.static_dir = absl::GetFlag(FLAGS_http_static_dir);
#ifdef PR_WEB_DIR
    if (http_options.static_dir.empty() && std::filesystem::is_directory(PR_WEB_DIR)) {
      http_options.static_dir = PR_WEB_DIR;
    }
#endif
    if (http_options.static_dir == "none") http_options.static_dir.clear();
    http_options.max_sse_connections = absl::GetFlag(FLAGS_http_max_sse_connections);
    http_options.max_body_bytes = absl::GetFlag(FLAGS_http_max_body_bytes);
    if (http_options.max_sse_connections < 1) {
      return Fail("--http_max_sse_connections must be at least 1");
    }
    http_server =
        std::make_unique<http::HttpServer>(**store, http_library, http_jobs, streams, http_options);
    auto http_port = http_server->Start(http_listen);
    if (!http_port.ok()) return Fail(std::string(http_port.status().message()));
    if (!absl::GetFlag(FLAGS_http_port_file).empty()) {
      const std::string tmp = absl::GetFlag(FLAGS_http_port_file) + ".tmp";
      std::ofstream(tmp) << *http_port << "\n";
      std::filesystem::rename(tmp, absl::GetFlag(FLAGS_http_port_file), ec);
    }
    std::printf("prserver dashboard on http://%s:%d/\n",
                http_listen.substr(0, http_listen.rfind(':')).c_str(), *http_port);
  }

  const std::string host =
      absl::GetFlag(FLAGS_listen).substr(0, absl::GetFlag(FLAGS_listen).rfind(':'));
  if (!absl::GetFlag(FLAGS_port_file).empty()) {
    const std::string tmp = absl::GetFlag(FLAGS_port_file) + ".tmp";
    std::ofstream(tmp) << port << "\n";
    std::filesystem::rename(tmp, absl::GetFlag(FLAGS_port_file), ec);
  }
  std::printf("prserver listening on %s:%d (database %s, %d workers, %s)\n", host.c_str(), port,
              db_name.c_str(), workers,
              auth.enabled()
                  ? (absl::GetFlag(FLAGS_open_reflection) ? "auth on; health and reflection open"
                                                          : "auth on; health open")
                  : "no auth");
  std::fflush(stdout);

  int signal_number = 0;
  sigwait(&signals, &signal_number);
  LogInfo(absl::StrCat("signal ", signal_number, ": shutting down"));
  health.Shutdown();
  idle_streams.CancelAll();
  service.BeginShutdown();
  if (http_server != nullptr) http_server->Shutdown();
  scheduler.Shutdown();
  // Open calls get the grace period to finish; then Shutdown with a
  // deadline of now cancels what is left and closes idle connections at
  // once (see call_tracker.h for why not Shutdown(now + grace)).
  if (!calls->WaitUntilIdle(absl::Now() +
                            absl::Seconds(absl::GetFlag(FLAGS_shutdown_grace_seconds)))) {
    LogWarning("calls still open after --shutdown_grace_seconds; cancelling them");
  }
  server->Shutdown(std::chrono::system_clock::now());
  LogInfo("stopped");
  return 0;
}
