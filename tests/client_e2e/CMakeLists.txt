# prclient's tests: unit tests of its local logic, and an end-to-end script
# that drives the real prclient binary against a real prserver.
add_executable(pr_client_unit_tests client_unit_test.cc)
target_link_libraries(pr_client_unit_tests PRIVATE prclient_lib GTest::gtest_main)
gtest_discover_tests(pr_client_unit_tests DISCOVERY_TIMEOUT 30 LABELS client)

if(TARGET prserver)
  add_test(NAME client_e2e
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/client_e2e_test.sh
                   $<TARGET_FILE:prserver> $<TARGET_FILE:prclient>)
  set_tests_properties(client_e2e PROPERTIES TIMEOUT 300 LABELS "client;service")
endif()

if(TARGET prserver)
  foreach(language python node)
    add_test(NAME ${language}_client_example
             COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/other_languages_test.sh
                     $<TARGET_FILE:prserver> ${language})
    set_tests_properties(${language}_client_example PROPERTIES TIMEOUT 300 SKIP_RETURN_CODE 77
                         LABELS "client;service")
  endforeach()
endif()
