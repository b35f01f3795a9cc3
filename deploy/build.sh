#!/usr/bin/env bash
# Configures (once) and builds the project into build/, two jobs at a time.
# Usage: deploy/build.sh [ninja targets...]   (default: everything)
set -euo pipefail
cd "$(dirname "$0")/.."
if [[ ! -f build/build.ninja ]]; then
  cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release
fi
ninja -C build -j"${BUILD_JOBS:-2}" "$@"
