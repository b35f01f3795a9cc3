# What the service tests and the end-to-end benchmark share: temporary
# directories, real prserver processes and their threads' figures. No
# GoogleTest here, so that the benchmark links it too.
add_library(pr_test_support
  prserver_process.cc
  thread_stats.cc
  temp_dir.cc
)
target_include_directories(pr_test_support PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(pr_test_support PUBLIC pr_proto PkgConfig::GRPCPP absl::status absl::time
                                             absl::strings)
target_compile_definitions(pr_test_support PRIVATE PRSERVER_PATH="$<TARGET_FILE:prserver>")
add_dependencies(pr_test_support prserver)
