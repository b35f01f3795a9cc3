#!/usr/bin/env bash
# Builds the project with clang-14 under a sanitizer and runs the tests.
#
#   deploy/sanitize.sh asan [ctest args...]   ASan + UBSan into build-asan/
#   deploy/sanitize.sh tsan [ctest args...]   TSan into build-tsan/
#
# Extra arguments go to ctest (e.g. `-R Restart` or `-L service`). The
# service tests start the prserver binary of the same build tree, so the
# server runs sanitized too; a report in it makes the server exit non-zero,
# which ServerProcess turns into a test failure.
#
# Debian's gRPC, protobuf, Abseil and SQLite are not instrumented. ASan and
# UBSan do not need them to be. TSan does (it must see every lock), so its
# build links a shim that tells TSan about absl::Mutex
# (deploy/sanitizers/tsan_absl_mutex.cc)
# and its suppressions cover the libraries' own internals only; see
# deploy/sanitizers/tsan.supp for what is suppressed and why.
set -euo pipefail
cd "$(dirname "$0")/.."
root=$PWD
kind=${1:-}
shift || true
case $kind in
  asan)
    dir=build-asan
    # fuzzer-no-link: the same tree also builds the fuzz targets
    # (PR_BUILD_FUZZ), so CI compiles the project with clang once, not twice;
    # `FUZZ_BUILD_DIR=build-asan deploy/fuzz.sh` runs them from here.
    flags="-fsanitize=address,undefined,fuzzer-no-link -fno-sanitize-recover=all -fno-omit-frame-pointer"
    fuzz=ON
    ;;
  tsan)
    dir=build-tsan
    flags="-fsanitize=thread -fno-omit-frame-pointer"
    fuzz=OFF
    ;;
  *)
    echo "usage: deploy/sanitize.sh asan|tsan [ctest args...]" >&2
    exit 1
    ;;
esac

bash deploy/setup.sh

# Sanitizer options. halt_on_error: the first report ends the process with
# a non-zero status, so nothing is ever reported and then ignored.
# They are exported for the build too: gtest_discover_tests runs the test
# binaries while building.
export ASAN_OPTIONS="halt_on_error=1:abort_on_error=0:detect_leaks=1:detect_stack_use_after_return=1:strict_init_order=1:check_initialization_order=1:print_summary=1"
export LSAN_OPTIONS="suppressions=$root/deploy/sanitizers/lsan.supp:print_suppressions=0"
export UBSAN_OPTIONS="halt_on_error=1:print_stacktrace=1:report_error_type=1"
# Servers started by the service tests get SIGTERM at each test's end (not
# SIGKILL), so their exit-time leak check runs (tests/service/server_process.cc).
export PR_TEST_STOP_SERVER=graceful
# report_thread_leaks=0: gRPC leaves its own threads (timer, executor)
# running at exit by design.
export TSAN_OPTIONS="halt_on_error=1:report_thread_leaks=0:second_deadlock_stack=1:suppressions=$root/deploy/sanitizers/tsan.supp:print_suppressions=0"

if [[ ! -f $dir/build.ninja ]]; then
  # -O1: a sanitized run is several times slower than Release already; -O1
  # keeps it bearable while keeping stacks readable. No NDEBUG: asserts on.
  cmake -S . -B "$dir" -G Ninja \
    -DCMAKE_CXX_COMPILER=clang++-14 \
    -DCMAKE_BUILD_TYPE=Sanitize \
    -DCMAKE_CXX_FLAGS_SANITIZE="-O1 -g $flags" \
    -DCMAKE_EXE_LINKER_FLAGS_SANITIZE="$flags" \
    -DCMAKE_SHARED_LINKER_FLAGS_SANITIZE="$flags" \
    -DPR_SANITIZER="$kind" -DPR_BUILD_FUZZ=$fuzz \
    -DPR_BUILD_BENCH=OFF
fi
ninja -C "$dir" -j"${BUILD_JOBS:-2}"

# Sanitized tests are slower: a longer default timeout than deploy/test.sh
# (for tests without a TIMEOUT of their own).
ctest --test-dir "$dir" --output-on-failure -j2 --timeout 900 "$@"
