# Google Benchmark binaries. Run them from a Release build; see
# docs/performance.md for the commands and the recorded numbers.
add_executable(pr_bench_core core_bench.cc)
target_link_libraries(pr_bench_core PRIVATE pr_core benchmark::benchmark)

add_executable(pr_bench_paper paper_bench.cc)
target_link_libraries(pr_bench_paper PRIVATE pr_paper benchmark::benchmark)
if(PR_BUILD_SERVICE)
  add_subdirectory(service)
endif()
