# The service: adapts the learning core to gRPC and SQLite.
add_library(pr_server
  auth.cc
  call_tracker.cc
  events.cc
  health_service.cc
  idle_streams.cc
  job_runner.cc
  job_stream.cc
  log.cc
  names.cc
  parse_error_interceptor.cc
  quote.cc
  reflection_service.cc
  scheduler.cc
  service.cc
  sqlite.cc
  store.cc
  validation.cc
  watcher_limits.cc
)
target_include_directories(pr_server PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(pr_server
  PUBLIC pr_core pr_proto PkgConfig::SQLITE3 absl::synchronization absl::time absl::status
         absl::statusor absl::strings absl::random_random absl::str_format
  PRIVATE nlohmann_json::nlohmann_json
)

add_executable(prserver main.cc)
# Not grpc++_reflection: prserver serves its own (server/reflection_service.h).
target_link_libraries(prserver PRIVATE pr_server absl::flags absl::flags_parse
                                       absl::flags_usage)
