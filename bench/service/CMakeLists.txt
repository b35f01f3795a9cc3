# End-to-end benchmark of the service: starts a real prserver and drives it
# through the generated gRPC client. See docs/performance.md, "Service (end
# to end)".
add_executable(pr_bench_service
  bench_report.cc
  process_stats.cc
  service_bench.cc
)
target_include_directories(pr_bench_service PRIVATE ${PROJECT_SOURCE_DIR})
target_link_libraries(pr_bench_service PRIVATE pr_core pr_proto pr_test_support absl::flags absl::flags_parse
                                               absl::flags_usage absl::str_format absl::time)
target_compile_definitions(pr_bench_service PRIVATE PRSERVER_PATH="$<TARGET_FILE:prserver>")
add_dependencies(pr_bench_service prserver)

# Replicas on PostgreSQL against one server on SQLite; see docs/performance.md,
# "Replicas".
add_executable(pr_bench_replicas replica_bench.cc)
target_include_directories(pr_bench_replicas PRIVATE ${PROJECT_SOURCE_DIR})
target_link_libraries(pr_bench_replicas PRIVATE pr_proto pr_test_support absl::flags
                                                absl::flags_parse absl::str_format absl::time)
add_dependencies(pr_bench_replicas prserver)
