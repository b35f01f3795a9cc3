// `prserver health [--address=HOST:PORT] [--service=NAME] [--timeout=SECONDS]`:
// asks a running prserver's grpc.health.v1.Health/Check (never
// authenticated, see health_service.h) and exits 0 when it answers SERVING,
// 1 otherwise (not serving, unreachable, too slow), saying which on stderr.
// For container health checks (deploy/docker/Dockerfile), where no other
// gRPC client is installed. Plaintext only: a server with --tls_cert is
// probed by its orchestrator's own gRPC probe instead.
#ifndef POLICY_REUSE_SERVER_HEALTH_COMMAND_H_
#define POLICY_REUSE_SERVER_HEALTH_COMMAND_H_

namespace policy_reuse::server {

// `argv[0]` is "health"; the rest are the command's flags.
int RunHealthCommand(int argc, char** argv);

}  // namespace policy_reuse::server

#endif  // POLICY_REUSE_SERVER_HEALTH_COMMAND_H_
