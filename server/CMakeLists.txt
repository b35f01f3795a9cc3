# The service: adapts the learning core to gRPC, SQLite and PostgreSQL.

# The server's private records (not part of the API): a job's checkpoint
# and the form its events are stored in.
set(PR_INTERNAL_GEN ${CMAKE_CURRENT_BINARY_DIR}/gen)
set(PR_INTERNAL_SOURCES)
foreach(name job_checkpoint event_batch)
  set(proto ${CMAKE_CURRENT_SOURCE_DIR}/${name}.proto)
  add_custom_command(
    OUTPUT ${PR_INTERNAL_GEN}/server/${name}.pb.cc ${PR_INTERNAL_GEN}/server/${name}.pb.h
    COMMAND ${CMAKE_COMMAND} -E make_directory ${PR_INTERNAL_GEN}
    COMMAND protobuf::protoc
    ARGS --proto_path=${PROJECT_SOURCE_DIR} --proto_path=${PROJECT_SOURCE_DIR}/proto
         --cpp_out=${PR_INTERNAL_GEN} ${proto}
    DEPENDS ${proto}
    COMMENT "Generating C++ from ${name}.proto")
  list(APPEND PR_INTERNAL_SOURCES ${PR_INTERNAL_GEN}/server/${name}.pb.cc)
endforeach()
add_library(pr_internal_proto ${PR_INTERNAL_SOURCES})
target_include_directories(pr_internal_proto PUBLIC ${PR_INTERNAL_GEN})
target_link_libraries(pr_internal_proto PUBLIC pr_proto)
set_target_properties(pr_internal_proto PROPERTIES CXX_CLANG_TIDY "")
target_compile_options(pr_internal_proto PRIVATE -w)

add_library(pr_server
  auth.cc
  call_tracker.cc
  event_batch.cc
  event_sink.cc
  event_wire.cc
  events.cc
  executor.cc
  failure_log.cc
  job_lifecycle.cc
  health_service.cc
  idle_streams.cc
  job_runner.cc
  jobs.cc
  job_stream.cc
  library.cc
  log.cc
  names.cc
  parse_error_interceptor.cc
  policy_message.cc
  policy_table_cache.cc
  policy_upload.cc
  quote.cc
  reflection_service.cc
  postgres_store.cc
  scheduler.cc
  scheduler_replicas.cc
  service.cc
  similarity_job.cc
  similarity_prior.cc
  similarity_spec.cc
  sqlite.cc
  sqlite_store.cc
  wal_checkpointer.cc
  store.cc
  stored_inputs.cc
  store_copy.cc
  store_rows.cc
  thread_priority.cc
  validation.cc
  watch_reactor.cc
  watcher_limits.cc
)
target_include_directories(pr_server PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(pr_server
  PUBLIC pr_core pr_proto PkgConfig::SQLITE3 absl::synchronization absl::time absl::status
         absl::statusor absl::strings absl::random_random absl::str_format
  PRIVATE nlohmann_json::nlohmann_json PkgConfig::PQXX PkgConfig::LIBPQ
  PUBLIC pr_internal_proto
)

add_executable(prserver main.cc copy_command.cc health_command.cc)
# Not grpc++_reflection: prserver serves its own (server/reflection_service.h).
target_link_libraries(prserver PRIVATE pr_server absl::flags absl::flags_parse
                                       absl::flags_usage)

# The HTTP dashboard and its JSON/SSE API (server/http/http_server.h), on
# Debian's cpp-httplib (libcpp-httplib-dev: a maintained HTTP/1.1 server,
# not a hand-written parser; Debian builds it as a shared library).
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)
add_library(pr_http http/curve.cc http/event_stream.cc http/http_server.cc)
target_link_libraries(pr_http PUBLIC pr_server PkgConfig::HTTPLIB
                      PRIVATE nlohmann_json::nlohmann_json)
target_link_libraries(prserver PRIVATE pr_http)
# The dashboard built beside it (web/CMakeLists.txt), the default of
# --http_static_dir.
target_compile_definitions(prserver PRIVATE PR_WEB_DIR="${PR_WEB_OUT}")
