// Process exit codes of prclient, a contract with the scripts that call it.
//
//   0        success
//   1        usage error or local failure (bad flag, unreadable file, ...)
//   2        the job a --follow or watch waited for ended FAILED or CANCELLED
//   10 + c   the server answered with gRPC status code c, e.g. 15 NOT_FOUND,
//            13 INVALID_ARGUMENT, 24 UNAVAILABLE (server unreachable)
//
// The RPC range starts at 10 so that it can never collide with the first
// three, and so that `code - 10` recovers the gRPC status code.
#ifndef POLICY_REUSE_CLIENT_EXIT_CODES_H_
#define POLICY_REUSE_CLIENT_EXIT_CODES_H_

#include <grpcpp/support/status.h>

namespace prclient {

inline constexpr int kExitOk = 0;
inline constexpr int kExitLocalError = 1;
inline constexpr int kExitJobUnsuccessful = 2;
inline constexpr int kExitRpcBase = 10;

inline int ExitCodeForRpc(grpc::StatusCode code) {
  return code == grpc::StatusCode::OK ? kExitOk : kExitRpcBase + static_cast<int>(code);
}

// The help footer, kept beside the constants it documents.
inline constexpr char kExitCodesHelp[] =
    "Exit codes:\n"
    "  0       success\n"
    "  1       usage error or local failure\n"
    "  2       the followed/watched job ended FAILED or CANCELLED\n"
    "  10+N    RPC failed with gRPC status N (13 INVALID_ARGUMENT, 15 NOT_FOUND,\n"
    "          16 ALREADY_EXISTS, 19 FAILED_PRECONDITION, 24 UNAVAILABLE, ...)\n"
    "\n"
    "Environment: PRSERVER_ADDRESS (--server), PRSERVER_TOKEN (--token),\n"
    "PRSERVER_CA_FILE (--ca-file).";

}  // namespace prclient

#endif  // POLICY_REUSE_CLIENT_EXIT_CODES_H_
