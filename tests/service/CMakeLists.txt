# Integration tests: a real prserver process on an OS-picked loopback port,
# a fresh SQLite file per test, driven through the generated client.
add_executable(pr_service_tests
  cancel_test.cc
  flow_test.cc
  grpcurl_test.cc
  import_test.cc
  library_test.cc
  lifecycle_test.cc
  limits_test.cc
  methods_test.cc
  priority_test.cc
  protocol_test.cc
  reflection_client.cc
  restart_test.cc
  security_test.cc
  similarity_test.cc
  slow_reuse_test.cc
  soak_test.cc
  server_process.cc
  strictness_test.cc
  test_util.cc
  validation_test.cc
  watch_test.cc
)
target_link_libraries(pr_service_tests PRIVATE pr_core pr_proto pr_test_support PkgConfig::SQLITE3
  GTest::gtest_main GTest::gmock)
gtest_discover_tests(pr_service_tests DISCOVERY_TIMEOUT 30 PROPERTIES TIMEOUT 120 LABELS service)

# What the in-process store tests share, here and in tests/postgres.
add_library(pr_store_test_util STATIC store_test_util.cc)
target_include_directories(pr_store_test_util PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(pr_store_test_util PUBLIC pr_server GTest::gtest)

# In-process tests of the server library's parts that a client cannot see
# (store options, the job lifecycle on real SQLite files, names, tokens), and
# regression tests for what the fuzzers found.
add_executable(pr_server_unit_tests
  auth_test.cc
  event_batch_test.cc
  event_sink_test.cc
  failure_log_test.cc
  job_stream_test.cc
  library_jobs_test.cc
  names_test.cc
  policy_table_cache_test.cc
  server_process.cc
  store_lifecycle_test.cc
  wal_checkpointer_test.cc
  store_options_test.cc
)
target_link_libraries(pr_server_unit_tests PRIVATE pr_server pr_store_test_util pr_test_support
  PkgConfig::SQLITE3
  GTest::gtest_main GTest::gmock)
gtest_discover_tests(pr_server_unit_tests DISCOVERY_TIMEOUT 30 PROPERTIES TIMEOUT 60)
