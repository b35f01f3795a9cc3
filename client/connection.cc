#include "client/connection.h"

#include <chrono>
#include <limits>

namespace prclient {

Connection::Connection(const GlobalOptions& options) : options_(options) {
  grpc::ChannelArguments args;
  // Export streams chunks and FULL policies carry a whole table; let a
  // large map's table through rather than fail on the 4 MiB default.
  args.SetMaxReceiveMessageSize(std::numeric_limits<int>::max());
  args.SetMaxSendMessageSize(std::numeric_limits<int>::max());
  channel_ = grpc::CreateCustomChannel(options_.server, grpc::InsecureChannelCredentials(), args);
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
