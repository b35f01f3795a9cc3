# Tests against a real PostgreSQL server: the store contract on both
# backends, and prserver processes on --db=postgresql://... . The private
# cluster they use is started once per test run by a CTest fixture
# (pg_cluster.sh start) and stopped after the last of them.
set(PR_PG_STATE_DIR ${CMAKE_CURRENT_BINARY_DIR}/cluster)
add_test(NAME postgres_cluster_start
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/pg_cluster.sh start ${PR_PG_STATE_DIR})
set_tests_properties(postgres_cluster_start PROPERTIES FIXTURES_SETUP postgres TIMEOUT 120)
add_test(NAME postgres_cluster_stop
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/pg_cluster.sh stop ${PR_PG_STATE_DIR})
set_tests_properties(postgres_cluster_stop PROPERTIES FIXTURES_CLEANUP postgres TIMEOUT 120)

add_library(pr_pg_test_cluster STATIC pg_test_cluster.cc)
target_include_directories(pr_pg_test_cluster PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(pr_pg_test_cluster PUBLIC PkgConfig::PQXX PkgConfig::LIBPQ GTest::gtest)
target_compile_definitions(pr_pg_test_cluster PRIVATE PR_PG_STATE_DIR="${PR_PG_STATE_DIR}")

# A cluster of one test's own (private_cluster.h), for the tests that
# restart or crash the database.
add_library(pr_pg_private_cluster STATIC private_cluster.cc)
target_include_directories(pr_pg_private_cluster PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(pr_pg_private_cluster PUBLIC absl::status PRIVATE absl::strings)
target_compile_definitions(pr_pg_private_cluster PRIVATE
  PR_PG_CLUSTER_SCRIPT="${CMAKE_CURRENT_SOURCE_DIR}/pg_cluster.sh")

add_executable(pr_store_contract_tests store_contract_test.cc)
target_link_libraries(pr_store_contract_tests PRIVATE pr_server pr_store_test_util pr_pg_test_cluster
  PkgConfig::SQLITE3 GTest::gtest_main GTest::gmock)
gtest_discover_tests(pr_store_contract_tests DISCOVERY_TIMEOUT 30
  PROPERTIES TIMEOUT 120 FIXTURES_REQUIRED postgres LABELS store)

add_executable(pr_postgres_service_tests
  postgres_service_test.cc
  ${PROJECT_SOURCE_DIR}/tests/service/server_process.cc
  ${PROJECT_SOURCE_DIR}/tests/service/test_util.cc
)
target_link_libraries(pr_postgres_service_tests PRIVATE pr_core pr_proto pr_test_support
  pr_pg_test_cluster pr_pg_private_cluster GTest::gtest_main GTest::gmock)
add_dependencies(pr_postgres_service_tests prserver)
gtest_discover_tests(pr_postgres_service_tests DISCOVERY_TIMEOUT 30
  PROPERTIES TIMEOUT 180 FIXTURES_REQUIRED postgres LABELS service)

add_executable(pr_replicas_tests
  replicas_test.cc
  ${PROJECT_SOURCE_DIR}/tests/service/test_util.cc
)
target_link_libraries(pr_replicas_tests PRIVATE pr_core pr_proto pr_test_support
  pr_pg_test_cluster pr_pg_private_cluster GTest::gtest_main GTest::gmock)
add_dependencies(pr_replicas_tests prserver)
gtest_discover_tests(pr_replicas_tests DISCOVERY_TIMEOUT 30
  PROPERTIES TIMEOUT 120 FIXTURES_REQUIRED postgres LABELS service)

# Moving a library between stores (server/store_copy.h): in process, every
# direction between SQLite and PostgreSQL; and `prserver copy` between real
# prserver processes' databases.
add_executable(pr_store_copy_tests store_copy_test.cc)
target_link_libraries(pr_store_copy_tests PRIVATE pr_server pr_store_test_util pr_pg_test_cluster
  pr_test_support PkgConfig::SQLITE3 GTest::gtest_main GTest::gmock)
gtest_discover_tests(pr_store_copy_tests DISCOVERY_TIMEOUT 30
  PROPERTIES TIMEOUT 120 FIXTURES_REQUIRED postgres LABELS store)

add_executable(pr_copy_service_tests
  copy_service_test.cc
  ${PROJECT_SOURCE_DIR}/tests/service/server_process.cc
  ${PROJECT_SOURCE_DIR}/tests/service/test_util.cc
)
target_link_libraries(pr_copy_service_tests PRIVATE pr_core pr_proto pr_test_support
  pr_pg_test_cluster PkgConfig::SQLITE3 GTest::gtest_main GTest::gmock)
add_dependencies(pr_copy_service_tests prserver)
gtest_discover_tests(pr_copy_service_tests DISCOVERY_TIMEOUT 30
  PROPERTIES TIMEOUT 180 FIXTURES_REQUIRED postgres LABELS service)
