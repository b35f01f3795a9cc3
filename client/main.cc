// prclient: the command-line client of the Policy Reuse service.
//
// Subcommands mirror the RPCs of proto/policyreuse/v1/policy_reuse.proto,
// after kubectl and gh: `prclient RESOURCE VERB [ARGS]`, plus submit-task
// and watch for the job workflow. Global flags may come before or after the
// subcommand.
#include <CLI/CLI.hpp>
#include <cstdlib>
#include <exception>
#include <string>

#include "client/commands.h"
#include "client/connection.h"
#include "client/errors.h"
#include "client/exit_codes.h"
#include "client/options.h"

namespace {

int Run(int argc, char** argv) {
  // gRPC logs connection failures to stderr on its own, and the status that
  // prclient prints says the same in one line. GRPC_VERBOSITY set by the
  // user still wins, for debugging.
  setenv("GRPC_VERBOSITY", "NONE", /*overwrite=*/0);
  prclient::GlobalOptions globals;
  CLI::App app{"Command-line client of the Policy Reuse service.", "prclient"};
  // Set before any subcommand exists: subcommands inherit both.
  app.footer(prclient::kExitCodesHelp);
  app.fallthrough();
  app.require_subcommand(1);
  app.set_help_all_flag("--help-all", "Show help for every subcommand");

  app.add_option("-s,--server", globals.server, "Server address host:port")
      ->envname("PRSERVER_ADDRESS")
      ->capture_default_str();
  app.add_option("-o,--output", globals.output, "table (for people) or json (protobuf JSON)")
      ->check(CLI::IsMember({"table", "json"}))
      ->capture_default_str();
  app.add_option("--timeout", globals.timeout_seconds,
                 "Seconds each call may take, 0 for no limit (watching is not limited)")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  // No default shown: the help text must not print a secret from the
  // environment.
  app.add_option("--token", globals.token, "Bearer token sent as 'authorization' metadata")
      ->envname("PRSERVER_TOKEN");
  app.add_flag("--tls", globals.tls, "Connect with TLS, trusting the system's root certificates");
  app.add_option("--ca-file", globals.ca_file, "Connect with TLS, trusting these PEM roots")
      ->envname("PRSERVER_CA_FILE");
  app.add_option("--tls-server-name", globals.tls_server_name,
                 "Check the server certificate against this name instead of --server's host");

  prclient::Action action;
  prclient::AddTaskCommands(app, action);
  prclient::AddJobCommands(app, action);
  prclient::AddPolicyCommands(app, action);
  prclient::AddDomainCommands(app, action);
  prclient::AddSimilarityCommands(app, action);

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    // --help is a ParseError with exit code 0; every real one is a usage
    // error, whatever number CLI11 gives it.
    return app.exit(e) == 0 ? prclient::kExitOk : prclient::kExitLocalError;
  }
  if (!action) return prclient::kExitLocalError;  // Unreachable: a subcommand is required.
  absl::StatusOr<std::unique_ptr<prclient::Connection>> connection =
      prclient::Connection::Open(globals);
  if (!connection.ok()) return prclient::ReportLocalError(connection.status());
  return action(**connection);
}

}  // namespace

int main(int argc, char** argv) {
  try {
    return Run(argc, argv);
  } catch (const std::exception& e) {
    // Nothing is expected to throw past CLI11's parse errors; if something
    // does, still keep the one-line error and exit code contract.
    return prclient::ReportLocalError(std::string("internal error: ") + e.what());
  }
}
