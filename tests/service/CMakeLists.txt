# Integration tests: a real prserver process on an OS-picked loopback port,
# a fresh SQLite file per test, driven through the generated client.
add_executable(pr_service_tests
  cancel_test.cc
  flow_test.cc
  protocol_test.cc
  restart_test.cc
  resume_cancel_test.cc
  slow_reuse_test.cc
  server_process.cc
  test_util.cc
  validation_test.cc
  watch_test.cc
)
target_link_libraries(pr_service_tests PRIVATE pr_core pr_proto GTest::gtest_main)
target_compile_definitions(pr_service_tests PRIVATE PRSERVER_PATH="$<TARGET_FILE:prserver>")
add_dependencies(pr_service_tests prserver)
gtest_discover_tests(pr_service_tests DISCOVERY_TIMEOUT 30 PROPERTIES TIMEOUT 120 LABELS service)

# Unit tests of server/ pieces that need no server process (names, tokens,
# validation), and regression tests for what the fuzzers found.
add_executable(pr_server_unit_tests names_test.cc)
target_link_libraries(pr_server_unit_tests PRIVATE pr_server GTest::gtest_main)
gtest_discover_tests(pr_server_unit_tests DISCOVERY_TIMEOUT 30)
