#!/usr/bin/env bash
# The test command: installs what is missing, builds everything, and runs
# every test (core unit tests, service integration tests against real
# prserver processes on SQLite and on a private PostgreSQL cluster, the
# prclient end-to-end test), then the dashboard in Debian's chromium
# (screenshots in out/dashboard).
set -euo pipefail
cd "$(dirname "$0")/.."
bash deploy/setup.sh
bash deploy/build.sh
ctest --test-dir build --output-on-failure -j2 --timeout 300
python3 tests/browser/dashboard_test.py --build build --out out/dashboard
