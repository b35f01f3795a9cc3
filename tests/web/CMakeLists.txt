# The HTTP dashboard's API: JSON and SSE against a real prserver
# (--http_listen on an OS-picked loopback port), and the curve in-process.
add_executable(pr_web_tests curve_test.cc http_api_test.cc http_client.cc sse_test.cc)
target_link_libraries(pr_web_tests PRIVATE pr_http pr_test_support nlohmann_json::nlohmann_json
                                           GTest::gtest_main)
gtest_discover_tests(pr_web_tests DISCOVERY_TIMEOUT 30 PROPERTIES TIMEOUT 120 LABELS web)
