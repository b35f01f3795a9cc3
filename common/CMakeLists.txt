# The learning core: domains, Q-learning, exploration strategies, pi-reuse,
# Policy Reuse and experiments. Knows nothing of gRPC or SQLite.
add_library(pr_core
  environment.cc
  converged_policy.cc
  evaluation.cc
  experiment.cc
  exploration.cc
  grid_map.cc
  office.cc
  parallel.cc
  policy_codec.cc
  policy_reuse.cc
  q_learning.cc
  q_table.cc
  statistics.cc
  task.cc
)
target_include_directories(pr_core PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(pr_core
  PUBLIC absl::status absl::statusor absl::strings
  PRIVATE nlohmann_json::nlohmann_json Threads::Threads
)
