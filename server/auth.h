// Bearer-token authentication of calls, and the start-up checks that keep a
// server from being exposed by accident.
//
// Tokens come from a file (one per line), the PRSERVER_TOKEN environment
// variable (comma-separated) or, visibly in `ps`, the --auth_token flag.
// Several tokens may be valid at once, so a token can be rotated without a
// restart of every client at the same moment.
//
// Thread-safety: an Authenticator is immutable after construction; Check()
// may be called from any thread.
#ifndef POLICY_REUSE_SERVER_AUTH_H_
#define POLICY_REUSE_SERVER_AUTH_H_

#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "grpcpp/server_context.h"

namespace policy_reuse::server {

class Authenticator {
 public:
  // No tokens: every call is allowed.
  explicit Authenticator(std::vector<std::string> tokens = {});

  bool enabled() const { return !tokens_.empty(); }

  // OK when auth is off or the call carries `authorization: Bearer <t>` for
  // one of the tokens; UNAUTHENTICATED otherwise. The comparison takes the
  // same time wherever the first differing byte is, so response times do
  // not reveal a token's prefix.
  grpc::Status Check(const grpc::ServerContextBase& context) const;

  // The same checks without gRPC (the HTTP dashboard): true when auth is off
  // or `presented` is one of the tokens (compared in constant time) ...
  bool Allows(absl::string_view presented) const;
  // ... or `authorization_value` is "Bearer <one of the tokens>".
  bool AllowsAuthorization(absl::string_view authorization_value) const;

 private:
  std::vector<std::string> tokens_;
};

// Every token from `flag_value` (one token), the lines of `file` (blank
// lines and lines starting with '#' skipped; surrounding spaces trimmed) and
// `env_value` (comma-separated). Errors: NOT_FOUND when the file cannot be
// read; INVALID_ARGUMENT for a token with spaces or control characters
// (which no HTTP/2 header could carry) or a file that names no token.
absl::StatusOr<std::vector<std::string>> LoadTokens(absl::string_view flag_value,
                                                    const std::string& file,
                                                    absl::string_view env_value);

// True when `listen` ("host:port") can only be reached from this machine:
// 127.0.0.0/8, localhost, [::1], or a unix: socket. "0.0.0.0", "[::]" and
// any other host name are not.
bool IsLoopbackAddress(absl::string_view listen);

}  // namespace policy_reuse::server

#endif  // POLICY_REUSE_SERVER_AUTH_H_
