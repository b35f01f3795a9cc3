#include "client/connection.h"

#include <chrono>
#include <limits>

#include "absl/strings/str_cat.h"
#include "client/files.h"

namespace prclient {

absl::StatusOr<std::unique_ptr<Connection>> Connection::Open(const GlobalOptions& options) {
  std::shared_ptr<grpc::ChannelCredentials> credentials;
  if (options.tls || !options.ca_file.empty()) {
    grpc::SslCredentialsOptions ssl;
    if (!options.ca_file.empty()) {
      absl::StatusOr<std::string> roots = ReadFileOrStdin(options.ca_file);
      if (!roots.ok()) return roots.status();
      ssl.pem_root_certs = *std::move(roots);
    }
    credentials = grpc::SslCredentials(ssl);
  } else {
    credentials = grpc::InsecureChannelCredentials();
  }
  return std::unique_ptr<Connection>(new Connection(options, credentials));
}

Connection::Connection(const GlobalOptions& options,
                       const std::shared_ptr<grpc::ChannelCredentials>& credentials)
    : options_(options) {
  grpc::ChannelArguments args;
  // FULL policies carry a whole table; let a large map's table through
  // rather than fail on the 4 MiB default.
  args.SetMaxReceiveMessageSize(std::numeric_limits<int>::max());
  args.SetMaxSendMessageSize(std::numeric_limits<int>::max());
  if (!options_.tls_server_name.empty()) {
    args.SetSslTargetNameOverride(options_.tls_server_name);
  }
  channel_ = grpc::CreateCustomChannel(options_.server, credentials, args);
  stub_ = policyreuse::v1::PolicyReuse::NewStub(channel_);
}

std::unique_ptr<grpc::ClientContext> Connection::CallContext() const {
  auto context = StreamContext();
  if (options_.timeout_seconds > 0) {
    context->set_deadline(std::chrono::system_clock::now() +
                          std::chrono::duration_cast<std::chrono::system_clock::duration>(
                              std::chrono::duration<double>(options_.timeout_seconds)));
  }
  return context;
}

std::unique_ptr<grpc::ClientContext> Connection::StreamContext() const {
  auto context = std::make_unique<grpc::ClientContext>();
  if (!options_.token.empty()) context->AddMetadata("authorization", "Bearer " + options_.token);
  return context;
}

}  // namespace prclient
