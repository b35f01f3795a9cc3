# The service: adapts the learning core to gRPC and SQLite.

# The private checkpoint record (not part of the API).
set(PR_CHECKPOINT_PROTO ${CMAKE_CURRENT_SOURCE_DIR}/job_checkpoint.proto)
set(PR_CHECKPOINT_GEN ${CMAKE_CURRENT_BINARY_DIR}/gen)
add_custom_command(
  OUTPUT ${PR_CHECKPOINT_GEN}/server/job_checkpoint.pb.cc ${PR_CHECKPOINT_GEN}/server/job_checkpoint.pb.h
  COMMAND ${CMAKE_COMMAND} -E make_directory ${PR_CHECKPOINT_GEN}
  COMMAND protobuf::protoc
  ARGS --proto_path=${PROJECT_SOURCE_DIR} --proto_path=${PROJECT_SOURCE_DIR}/proto
       --cpp_out=${PR_CHECKPOINT_GEN} ${PR_CHECKPOINT_PROTO}
  DEPENDS ${PR_CHECKPOINT_PROTO}
  COMMENT "Generating C++ from job_checkpoint.proto")
add_library(pr_checkpoint_proto ${PR_CHECKPOINT_GEN}/server/job_checkpoint.pb.cc)
target_include_directories(pr_checkpoint_proto PUBLIC ${PR_CHECKPOINT_GEN})
target_link_libraries(pr_checkpoint_proto PUBLIC pr_proto)
set_target_properties(pr_checkpoint_proto PROPERTIES CXX_CLANG_TIDY "")
target_compile_options(pr_checkpoint_proto PRIVATE -w)

add_library(pr_server
  auth.cc
  call_tracker.cc
  events.cc
  job_lifecycle.cc
  health_service.cc
  idle_streams.cc
  job_runner.cc
  job_stream.cc
  log.cc
  names.cc
  parse_error_interceptor.cc
  policy_upload.cc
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
  PRIVATE nlohmann_json::nlohmann_json pr_checkpoint_proto
)

add_executable(prserver main.cc)
# Not grpc++_reflection: prserver serves its own (server/reflection_service.h).
target_link_libraries(prserver PRIVATE pr_server absl::flags absl::flags_parse
                                       absl::flags_usage)
