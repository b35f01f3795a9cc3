# The learning core: domains, Q-learning, exploration strategies, pi-reuse,
# Policy Reuse and experiments. Knows nothing of gRPC or SQLite.
# The Q table and its file formats alone, for clients that read and write
# exported policies without the rest of the core.
# (q_table.h breaks ties with common/random.h, hence pcg-cpp here.)
add_library(pr_pcg INTERFACE)
target_include_directories(pr_pcg SYSTEM INTERFACE ${PCG_INCLUDE_DIR})
add_library(pr_codec policy_codec.cc q_table.cc)
target_include_directories(pr_codec PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(pr_codec
  PUBLIC pr_pcg absl::status absl::statusor absl::strings
  PRIVATE nlohmann_json::nlohmann_json
)

add_library(pr_core
  bandit.cc
  environment.cc
  converged_policy.cc
  evaluation.cc
  gain_stats.cc
  experiment.cc
  exploration.cc
  grid_map.cc
  library_decision.cc
  library_prior.cc
  method_recorder.cc
  office.cc
  office_2006.cc
  parallel.cc
  policy_reuse.cc
  prq.cc
  q_learning.cc
  random.cc
  reuse_method.cc
  reuse_policies.cc
  scratch_method.cc
  similarity_matrix.cc
  softmax.cc
  statistics.cc
  table2_method.cc
  task.cc
)
target_include_directories(pr_core PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(pr_core
  PUBLIC pr_codec absl::status absl::statusor absl::strings
  PRIVATE Threads::Threads
)
