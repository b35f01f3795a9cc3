// The global flags every subcommand shares.
#ifndef POLICY_REUSE_CLIENT_OPTIONS_H_
#define POLICY_REUSE_CLIENT_OPTIONS_H_

#include <string>

namespace prclient {

inline constexpr char kDefaultServer[] = "127.0.0.1:50051";

struct GlobalOptions {
  std::string server = kDefaultServer;
  // "table" for people, "json" (protobuf JSON) for scripts.
  std::string output = "table";
  // Deadline of each unary RPC and of an export; 0 means none. Watching a
  // job is not bounded by it, since a job may run for hours.
  double timeout_seconds = 30;
  // Sent as "authorization: Bearer <token>" when not empty.
  std::string token;
  // TLS (the server's --tls_cert/--tls_key). ca_file, a PEM bundle of
  // trusted roots, implies tls; without it the system roots are used.
  bool tls = false;
  std::string ca_file;
  // Overrides the name the server certificate is checked against, for a
  // certificate issued to a host name while dialing an IP address.
  std::string tls_server_name;

  bool json() const { return output == "json"; }
};

}  // namespace prclient

#endif  // POLICY_REUSE_CLIENT_OPTIONS_H_
