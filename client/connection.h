// The channel to the server and the per-call settings every RPC needs.
#ifndef POLICY_REUSE_CLIENT_CONNECTION_H_
#define POLICY_REUSE_CLIENT_CONNECTION_H_

#include <grpcpp/grpcpp.h>

#include <memory>

#include "client/options.h"
#include "policyreuse/v1/policy_reuse.grpc.pb.h"

namespace prclient {

class Connection {
 public:
  // Creates the channel lazily connecting to options.server. Plaintext:
  // the service is meant to sit behind a TLS-terminating proxy or on a
  // private network (the token is then the only credential).
  explicit Connection(const GlobalOptions& options);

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
  GlobalOptions options_;
  std::shared_ptr<grpc::Channel> channel_;
  std::unique_ptr<policyreuse::v1::PolicyReuse::Stub> stub_;
};

}  // namespace prclient

#endif  // POLICY_REUSE_CLIENT_CONNECTION_H_
