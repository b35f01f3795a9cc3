// The channel to the server and the per-call settings every RPC needs.
#ifndef POLICY_REUSE_CLIENT_CONNECTION_H_
#define POLICY_REUSE_CLIENT_CONNECTION_H_

#include <grpcpp/grpcpp.h>

#include <memory>

#include "absl/status/statusor.h"
#include "client/options.h"
#include "policyreuse/v1/policy_reuse.grpc.pb.h"

namespace prclient {

class Connection {
 public:
  // Creates a channel to options.server, which connects on first use:
  // TLS when options.tls or options.ca_file say so, else plaintext. Fails
  // only when the CA file cannot be read.
  static absl::StatusOr<std::unique_ptr<Connection>> Open(const GlobalOptions& options);

  Connection(const Connection&) = delete;
  Connection& operator=(const Connection&) = delete;

  policyreuse::v1::PolicyReuse::Stub& stub() { return *stub_; }
  const GlobalOptions& options() const { return options_; }

  // A context for one call that should finish promptly: the --timeout
  // deadline and the token.
  std::unique_ptr<grpc::ClientContext> CallContext() const;
  // A context for a stream that lasts as long as a job: the token only.
  std::unique_ptr<grpc::ClientContext> StreamContext() const;

 private:
  Connection(const GlobalOptions& options,
             const std::shared_ptr<grpc::ChannelCredentials>& credentials);

  GlobalOptions options_;
  std::shared_ptr<grpc::Channel> channel_;
  std::unique_ptr<policyreuse::v1::PolicyReuse::Stub> stub_;
};

}  // namespace prclient

#endif  // POLICY_REUSE_CLIENT_CONNECTION_H_
