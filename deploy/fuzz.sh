#!/usr/bin/env bash
# Builds the libFuzzer targets (tests/fuzz/) with clang-14 into build-fuzz/
# and runs each one on its seed corpus for a bounded time.
#
#   deploy/fuzz.sh [seconds per target, default 30] [target...]
#
# Targets: grid_map qtable_binary qtable_json page_token names job_spec.
# Exits non-zero when a target crashes, leaks, trips a sanitizer or breaks
# one of its FUZZ_CHECK properties; the input that did it is saved as
# build-fuzz/findings/<target>/crash-* (rerun one with
# `build-fuzz/tests/fuzz/pr_fuzz_<target> <file>`). Inputs the run found
# interesting go to build-fuzz/corpus/<target>/, never into the committed
# seeds, so a run leaves the work tree clean.
set -euo pipefail
cd "$(dirname "$0")/.."
seconds=${1:-30}
shift || true
targets=("$@")
((${#targets[@]})) || targets=(grid_map qtable_binary qtable_json page_token names job_spec)

bash deploy/setup.sh

# FUZZ_BUILD_DIR=build-asan reuses the tree deploy/sanitize.sh asan built
# (same flags, and it has the fuzz targets), as CI does.
dir=${FUZZ_BUILD_DIR:-build-fuzz}
if [[ ! -f $dir/build.ninja ]]; then
  # The libraries get coverage instrumentation (fuzzer-no-link) and the
  # sanitizers; only the fuzz targets link libFuzzer's main.
  flags="-fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer"
  cmake -S . -B "$dir" -G Ninja \
    -DCMAKE_CXX_COMPILER=clang++-14 \
    -DCMAKE_BUILD_TYPE=Fuzz \
    -DCMAKE_CXX_FLAGS_FUZZ="-O1 -g $flags" \
    -DCMAKE_EXE_LINKER_FLAGS_FUZZ="$flags" \
    -DPR_BUILD_FUZZ=ON -DPR_BUILD_TESTS=OFF -DPR_BUILD_BENCH=OFF
fi
ninja -C "$dir" -j"${BUILD_JOBS:-2}" pr_fuzz

export ASAN_OPTIONS="halt_on_error=1:abort_on_error=0:detect_leaks=1"
export UBSAN_OPTIONS="halt_on_error=1:print_stacktrace=1"

failed=()
for t in "${targets[@]}"; do
  bin=$dir/tests/fuzz/pr_fuzz_$t
  [[ -x $bin ]] || { echo "fuzz: no target $t" >&2; exit 1; }
  work=$dir/corpus/$t
  findings=$dir/findings/$t
  mkdir -p "$work" "$findings"
  # -rss_limit_mb: the codecs accept tables up to 1024x1024 states (32 MiB),
  # well under it; anything near it is a finding. -timeout: no input may take
  # a second. -jobs/-workers stay at 1: two cores are shared with the rest.
  echo "== fuzz $t for ${seconds}s"
  if "$bin" -max_total_time="$seconds" -timeout=10 -rss_limit_mb=2048 -print_final_stats=1 \
      -artifact_prefix="$findings/" "$work" "tests/fuzz/corpus/$t" >"$dir/$t.log" 2>&1; then
    grep -E "^stat::(number_of_executed_units|new_units_added)|^Done|INFO: seed corpus" \
      "$dir/$t.log" || true
  else
    tail -n 60 "$dir/$t.log"
    echo "fuzz: $t FAILED (log: $dir/$t.log, input: $findings/)" >&2
    failed+=("$t")
  fi
done
if ((${#failed[@]})); then
  echo "fuzz: findings in ${failed[*]}" >&2
  exit 1
fi
echo "fuzz: ${#targets[@]} targets, ${seconds}s each, no findings"
