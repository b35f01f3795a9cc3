# prclient, the command-line client. It speaks only the public API in proto/
# (no server code), so it shows what any other client can do; from common/ it
# takes only pr_codec, the file formats that `policies export` writes, and from
# experiment/ pr_svg, the SVG drawing `similarity show --svg` shares with it.
find_package(CLI11 CONFIG REQUIRED)

add_library(prclient_lib STATIC
  command_util.h
  commands.h
  commands_domains.cc
  commands_jobs.cc
  commands_policies.cc
  commands_similarity.cc
  commands_tasks.cc
  connection.cc
  describe.cc
  errors.cc
  files.cc
  follow.cc
  learning_flags.h
  names.cc
  output.cc
  paging.h
  progress.cc
  qtable_file.cc
  similarity_view.cc
  watch.cc
)
target_include_directories(prclient_lib PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(prclient_lib
  PUBLIC pr_proto pr_codec pr_svg PkgConfig::GRPCPP CLI11::CLI11
         absl::status absl::statusor absl::strings absl::str_format absl::time
  PRIVATE nlohmann_json::nlohmann_json
)

add_executable(prclient main.cc)
target_link_libraries(prclient PRIVATE prclient_lib)
