#include "server/log.h"

#include <atomic>
#include <cstdio>
#include <string>

#include "absl/synchronization/mutex.h"
#include "absl/time/clock.h"
#include "absl/time/time.h"

namespace policy_reuse::server {
namespace {

std::atomic<int> min_level{static_cast<int>(LogLevel::kInfo)};
absl::Mutex write_mu;

}  // namespace

bool SetLogLevel(absl::string_view name) {
  static constexpr absl::string_view kNames[] = {"debug", "info", "warning", "error"};
  for (int i = 0; i < 4; ++i) {
    if (name == kNames[i]) {
      min_level = i;
      return true;
    }
  }
  return false;
}

void Log(LogLevel level, absl::string_view message) {
  if (static_cast<int>(level) < min_level.load()) return;
  static constexpr char kTags[] = {'D', 'I', 'W', 'E'};
  const std::string when =
      absl::FormatTime("%Y-%m-%dT%H:%M:%E3SZ", absl::Now(), absl::UTCTimeZone());
  absl::MutexLock lock(&write_mu);
  std::fprintf(stderr, "%c %s prserver: %.*s\n", kTags[static_cast<int>(level)], when.c_str(),
               static_cast<int>(message.size()), message.data());
}

}  // namespace policy_reuse::server
