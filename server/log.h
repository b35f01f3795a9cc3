// Minimal leveled logging to stderr (this Abseil predates absl/log).
#ifndef POLICY_REUSE_SERVER_LOG_H_
#define POLICY_REUSE_SERVER_LOG_H_

#include "absl/strings/string_view.h"

namespace policy_reuse::server {

enum class LogLevel { kDebug = 0, kInfo = 1, kWarning = 2, kError = 3 };

// "debug", "info", "warning" or "error"; false for anything else.
bool SetLogLevel(absl::string_view name);

void Log(LogLevel level, absl::string_view message);
inline void LogInfo(absl::string_view m) { Log(LogLevel::kInfo, m); }
inline void LogWarning(absl::string_view m) { Log(LogLevel::kWarning, m); }
inline void LogError(absl::string_view m) { Log(LogLevel::kError, m); }
inline void LogDebug(absl::string_view m) { Log(LogLevel::kDebug, m); }

}  // namespace policy_reuse::server

#endif  // POLICY_REUSE_SERVER_LOG_H_
