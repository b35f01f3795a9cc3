# Unit and behaviour tests of the learning core (common/).
add_executable(pr_core_tests
  environment_test.cc
  experiment_test.cc
  exploration_test.cc
  grid_map_test.cc
  library_decision_test.cc
  library_prior_test.cc
  paper_results_test.cc
  policy_codec_test.cc
  policy_reuse_checkpoint_test.cc
  policy_reuse_test.cc
  q_learning_test.cc
  random_test.cc
  reuse_method_test.cc
  similarity_matrix_test.cc
  softmax_test.cc
)
target_link_libraries(pr_core_tests PRIVATE pr_core GTest::gtest_main GTest::gmock
  absl::strings nlohmann_json::nlohmann_json)
gtest_discover_tests(pr_core_tests DISCOVERY_TIMEOUT 60)
