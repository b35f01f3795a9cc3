#!/usr/bin/env bash
# The test command: installs what is missing, builds everything, and runs
# every test (core unit tests, service integration tests against real
# prserver processes, the prclient end-to-end test).
set -euo pipefail
cd "$(dirname "$0")/.."
bash deploy/setup.sh
bash deploy/build.sh
ctest --test-dir build --output-on-failure -j2 --timeout 300
