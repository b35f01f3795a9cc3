// The subcommands of prclient, one registration function per resource.
//
// Each registers its subcommands and flags on `app`; when the command line
// selects one of them, its callback stores in `action` what to run. main()
// runs the action after parsing, so every flag, global ones given after the
// subcommand included, has its value by then, and the connection has been
// set up from the global flags.
#ifndef POLICY_REUSE_CLIENT_COMMANDS_H_
#define POLICY_REUSE_CLIENT_COMMANDS_H_

#include <CLI/CLI.hpp>
#include <functional>

#include "client/connection.h"

namespace prclient {

// Runs the chosen command; returns the process exit code (exit_codes.h).
using Action = std::function<int(Connection&)>;

// Makes `run` the action when `command` is the one chosen.
inline void SetAction(CLI::App* command, Action& action, Action run) {
  command->callback([&action, run = std::move(run)] { action = run; });
}

// submit-task and watch.
void AddTaskCommands(CLI::App& app, Action& action);
// jobs list|get|cancel.
void AddJobCommands(CLI::App& app, Action& action);
// policies list|get|import|export|delete.
void AddPolicyCommands(CLI::App& app, Action& action);
// domains list|get|create|delete.
void AddDomainCommands(CLI::App& app, Action& action);
// similarity submit|show.
void AddSimilarityCommands(CLI::App& app, Action& action);

}  // namespace prclient

#endif  // POLICY_REUSE_CLIENT_COMMANDS_H_
