#include "tests/web/http_client.h"

#include <fstream>
#include <thread>

#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "absl/time/clock.h"

namespace policy_reuse::testing {

HttpPrserver::HttpPrserver(std::vector<std::string> extra_flags) {
  PrserverOptions options;
  options.log_to_file = true;
  options.flags = {"--http_listen=127.0.0.1:0", "--http_port_file=" + dir_.path() + "/http.port"};
  for (auto& f : extra_flags) options.flags.push_back(std::move(f));
  process_ = std::make_unique<PrserverProcess>(std::move(options));
}

absl::Status HttpPrserver::Start() {
  if (auto s = process_->Start(); !s.ok()) return s;
  // prserver writes the HTTP port file before the gRPC one, which Start
  // waited for.
  std::ifstream in(dir_.path() + "/http.port");
  if (!(in >> http_port_) || http_port_ <= 0) {
    return absl::InternalError(absl::StrCat("no HTTP port file; log: ", process_->LogTail()));
  }
  return absl::OkStatus();
}

std::unique_ptr<httplib::Client> HttpPrserver::Client() const {
  auto client = std::make_unique<httplib::Client>("127.0.0.1", http_port_);
  client->set_connection_timeout(10);
  client->set_read_timeout(10);
  return client;
}

std::vector<SseMessage> SseParser::Feed(const char* bytes, size_t size) {
  buffer_.append(bytes, size);
  std::vector<SseMessage> out;
  for (size_t end; (end = buffer_.find("\n\n")) != std::string::npos;) {
    const std::string block = buffer_.substr(0, end);
    buffer_.erase(0, end + 2);
    SseMessage message;
    bool any = false;
    for (absl::string_view line : absl::StrSplit(block, '\n')) {
      if (line.empty() || line[0] == ':') continue;
      any = true;
      if (absl::ConsumePrefix(&line, "id: ")) {
        if (!absl::SimpleAtoi(line, &message.id)) message.id = -2;
      } else if (absl::ConsumePrefix(&line, "event: ")) {
        message.event = std::string(line);
      } else if (absl::ConsumePrefix(&line, "data: ")) {
        message.data += std::string(line);
      }
    }
    if (any) out.push_back(std::move(message));
  }
  return out;
}

}  // namespace policy_reuse::testing
