# In-process tests of the store and the job lifecycle on real SQLite files.
add_executable(pr_store_tests store_lifecycle_test.cc)
target_link_libraries(pr_store_tests PRIVATE pr_server GTest::gtest_main GTest::gmock)
gtest_discover_tests(pr_store_tests DISCOVERY_TIMEOUT 30 PROPERTIES LABELS store)
