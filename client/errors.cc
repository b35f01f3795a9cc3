#include "client/errors.h"

#include <iostream>

#include "client/exit_codes.h"

namespace prclient {

std::string StatusCodeName(grpc::StatusCode code) {
  // gRPC and absl number their codes alike, and only absl names them.
  return absl::StatusCodeToString(static_cast<absl::StatusCode>(code));
}

int ReportRpcError(const grpc::Status& status) {
  std::cerr << "prclient: " << StatusCodeName(status.error_code()) << ": " << status.error_message()
            << std::endl;
  return ExitCodeForRpc(status.error_code());
}

int ReportLocalError(const absl::Status& status) { return ReportLocalError(status.message()); }

int ReportLocalError(absl::string_view message) {
  std::cerr << "prclient: " << message << std::endl;
  return kExitLocalError;
}

}  // namespace prclient
