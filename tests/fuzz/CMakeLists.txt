# libFuzzer targets (PR_BUILD_FUZZ, clang only). deploy/fuzz.sh builds them
# into build-fuzz/ with the whole tree instrumented for coverage
# (-fsanitize=fuzzer-no-link) and runs each one on its corpus/<target>/.
if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  message(FATAL_ERROR "PR_BUILD_FUZZ needs clang (libFuzzer); configure with clang++-14")
endif()

set(PR_FUZZ_FLAGS -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=all
                  -fno-omit-frame-pointer)

# pr_fuzz_<name> from <name>_fuzz.cc, linked with the given libraries.
function(pr_fuzz_target name)
  add_executable(pr_fuzz_${name} ${name}_fuzz.cc ${PR_FUZZ_EXTRA_SOURCES})
  target_compile_options(pr_fuzz_${name} PRIVATE ${PR_FUZZ_FLAGS})
  target_link_options(pr_fuzz_${name} PRIVATE ${PR_FUZZ_FLAGS})
  target_link_libraries(pr_fuzz_${name} PRIVATE ${ARGN})
  add_dependencies(pr_fuzz pr_fuzz_${name})
endfunction()

add_custom_target(pr_fuzz)
pr_fuzz_target(grid_map pr_core)
pr_fuzz_target(qtable_binary pr_codec)
pr_fuzz_target(qtable_json pr_codec)
pr_fuzz_target(page_token pr_server)
pr_fuzz_target(names pr_server)
set(PR_FUZZ_EXTRA_SOURCES fuzz_store.cc)
pr_fuzz_target(job_spec pr_server)

# Writes the seed corpus (tests/fuzz/make_seeds.cc).
add_executable(pr_fuzz_seeds make_seeds.cc)
target_link_libraries(pr_fuzz_seeds PRIVATE pr_server)
