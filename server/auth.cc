#include "server/auth.h"

#include <fstream>

#include "absl/strings/ascii.h"
#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"

namespace policy_reuse::server {
namespace {

// Compares every byte of the longer string, so the time taken depends on
// the lengths only, never on where the strings differ.
bool ConstantTimeEquals(absl::string_view a, absl::string_view b) {
  const size_t n = std::max(a.size(), b.size());
  unsigned char diff = a.size() == b.size() ? 0 : 1;
  for (size_t i = 0; i < n; ++i) {
    const unsigned char x = i < a.size() ? static_cast<unsigned char>(a[i]) : 0;
    const unsigned char y = i < b.size() ? static_cast<unsigned char>(b[i]) : 0;
    diff |= x ^ y;
  }
  return diff == 0;
}

absl::Status AddToken(absl::string_view raw, absl::string_view source,
                      std::vector<std::string>* out) {
  const absl::string_view token = absl::StripAsciiWhitespace(raw);
  if (token.empty()) return absl::OkStatus();
  for (const char c : token) {
    if (c <= ' ' || c == 0x7f) {
      return absl::InvalidArgumentError(
          absl::StrCat("a token from ", source, " contains a space or control character"));
    }
  }
  out->emplace_back(token);
  return absl::OkStatus();
}

}  // namespace

Authenticator::Authenticator(std::vector<std::string> tokens) : tokens_(std::move(tokens)) {}

bool Authenticator::Allows(absl::string_view presented) const {
  if (tokens_.empty()) return true;
  // Every token is compared, so the time does not say which one matched.
  bool match = false;
  for (const std::string& token : tokens_) match |= ConstantTimeEquals(presented, token);
  return match;
}

bool Authenticator::AllowsAuthorization(absl::string_view value) const {
  if (tokens_.empty()) return true;
  constexpr absl::string_view kBearer = "Bearer ";
  return absl::StartsWith(value, kBearer) && Allows(value.substr(kBearer.size()));
}

grpc::Status Authenticator::Check(const grpc::ServerContextBase& context) const {
  if (tokens_.empty()) return grpc::Status::OK;
  const auto& metadata = context.client_metadata();
  const auto it = metadata.find("authorization");
  if (it != metadata.end() &&
      AllowsAuthorization(absl::string_view(it->second.data(), it->second.size()))) {
    return grpc::Status::OK;
  }
  return grpc::Status(grpc::StatusCode::UNAUTHENTICATED,
                      "missing or wrong 'authorization: Bearer <token>' metadata");
}

absl::StatusOr<std::vector<std::string>> LoadTokens(absl::string_view flag_value,
                                                    const std::string& file,
                                                    absl::string_view env_value) {
  std::vector<std::string> tokens;
  if (auto s = AddToken(flag_value, "--auth_token", &tokens); !s.ok()) return s;
  for (absl::string_view part : absl::StrSplit(env_value, ',')) {
    if (auto s = AddToken(part, "PRSERVER_TOKEN", &tokens); !s.ok()) return s;
  }
  if (!file.empty()) {
    std::ifstream in(file);
    if (!in) return absl::NotFoundError(absl::StrCat("cannot read --auth_token_file ", file));
    const size_t before = tokens.size();
    std::string line;
    while (std::getline(in, line)) {
      if (absl::StartsWith(absl::StripLeadingAsciiWhitespace(line), "#")) continue;
      if (auto s = AddToken(line, "--auth_token_file", &tokens); !s.ok()) return s;
    }
    if (tokens.size() == before) {
      return absl::InvalidArgumentError(absl::StrCat("--auth_token_file ", file, " has no token"));
    }
  }
  return tokens;
}

bool IsLoopbackAddress(absl::string_view listen) {
  if (absl::StartsWith(listen, "unix:") || absl::StartsWith(listen, "unix-abstract:")) return true;
  if (absl::StartsWith(listen, "ipv4:") || absl::StartsWith(listen, "ipv6:")) {
    listen.remove_prefix(5);
  }
  absl::string_view host = listen;
  if (absl::StartsWith(host, "[")) {
    const size_t end = host.find(']');
    if (end == absl::string_view::npos) return false;
    host = host.substr(1, end - 1);
  } else if (const size_t colon = host.rfind(':'); colon != absl::string_view::npos) {
    host = host.substr(0, colon);
  }
  if (host == "localhost" || host == "::1") return true;
  // 127.0.0.0/8, as a numeric address only ("127.example.com" is a name).
  if (!absl::StartsWith(host, "127.")) return false;
  for (const char c : host) {
    if (c != '.' && !absl::ascii_isdigit(static_cast<unsigned char>(c))) return false;
  }
  return true;
}

}  // namespace policy_reuse::server
