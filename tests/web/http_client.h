// Test support: a prserver with --http_listen on an OS-picked loopback port,
// and a reader of Server-Sent Events streams.
#ifndef POLICY_REUSE_TESTS_WEB_HTTP_CLIENT_H_
#define POLICY_REUSE_TESTS_WEB_HTTP_CLIENT_H_

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "httplib.h"
#include "tests/support/prserver_process.h"
#include "tests/support/temp_dir.h"

namespace policy_reuse::testing {

// A real prserver serving HTTP too; its HTTP port is read from
// --http_port_file once it has started.
class HttpPrserver {
 public:
  explicit HttpPrserver(std::vector<std::string> extra_flags = {});
  absl::Status Start();
  int http_port() const { return http_port_; }
  // A client of the HTTP port with 10 s timeouts.
  std::unique_ptr<httplib::Client> Client() const;
  PrserverProcess& process() { return *process_; }
  const std::string& dir() const { return dir_.path(); }

 private:
  TempDir dir_;
  std::unique_ptr<PrserverProcess> process_;
  int http_port_ = 0;
};

struct SseMessage {
  int64_t id = -1;    // -1: none.
  std::string event;  // "" for the default.
  std::string data;
};

// Splits an event stream's bytes into messages as they arrive; comments
// (":" lines) are dropped.
class SseParser {
 public:
  // Returns the messages completed by `bytes`.
  std::vector<SseMessage> Feed(const char* bytes, size_t size);

 private:
  std::string buffer_;
};

}  // namespace policy_reuse::testing

#endif  // POLICY_REUSE_TESTS_WEB_HTTP_CLIENT_H_
