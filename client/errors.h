// Reporting failures: one readable line on stderr and the exit code that
// goes with it (see exit_codes.h).
#ifndef POLICY_REUSE_CLIENT_ERRORS_H_
#define POLICY_REUSE_CLIENT_ERRORS_H_

#include <grpcpp/support/status.h>

#include <string>

#include "absl/status/status.h"
#include "absl/strings/string_view.h"

namespace prclient {

// "NOT_FOUND" for grpc::StatusCode::NOT_FOUND.
std::string StatusCodeName(grpc::StatusCode code);

// Prints "prclient: <CODE_NAME>: <message>" and returns 10 + code.
int ReportRpcError(const grpc::Status& status);

// Prints "prclient: <message>" and returns kExitLocalError: a failure on
// this side of the wire (bad argument, unreadable file) whose status code
// would mean nothing to the user.
int ReportLocalError(const absl::Status& status);
int ReportLocalError(absl::string_view message);

}  // namespace prclient

#endif  // POLICY_REUSE_CLIENT_ERRORS_H_
