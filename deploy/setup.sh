#!/usr/bin/env bash
# Installs the build and test dependencies from Debian bookworm's packages.
# Runs apt-get only when something is missing, so a second run is instant.
set -euo pipefail

packages=(
  cmake ninja-build g++ pkg-config
  libgrpc++-dev protobuf-compiler-grpc libprotobuf-dev protobuf-compiler grpc-proto
  libabsl-dev libsqlite3-dev sqlite3 nlohmann-json3-dev libcli11-dev libpcg-cpp-dev
  libgtest-dev libgmock-dev libbenchmark-dev
  python3-grpcio python3-grpc-tools
  # The PostgreSQL backend (--db=postgresql://...): libpqxx and libpq to
  # build it, the server for the tests' private cluster
  # (tests/postgres/pg_cluster.sh).
  libpqxx-dev libpq-dev postgresql
  # deploy/sanitize.sh and deploy/fuzz.sh: clang with libFuzzer and the
  # sanitizer runtimes; llvm-14 for llvm-symbolizer (readable reports).
  clang-14 libclang-rt-14-dev llvm-14
  # The HTTP dashboard (server/http/) and its browser test (tests/browser/).
  libcpp-httplib-dev chromium chromium-driver
  # tests/deploy/: lints deploy/'s Compose file and Kubernetes manifests.
  yamllint
)

missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
sudo_cmd=()
[[ $(id -u) -eq 0 ]] || sudo_cmd=(sudo)
if ((${#missing[@]})); then
  echo "setup: installing ${missing[*]}"
  "${sudo_cmd[@]}" apt-get update -qq
  DEBIAN_FRONTEND=noninteractive "${sudo_cmd[@]}" apt-get install -y -qq --no-install-recommends \
    "${missing[@]}"
fi

# The dashboard's one npm dependency, uPlot, at the version package-lock.json
# pins (web/CMakeLists.txt stops the build without it). Node from Debian when
# there is none.
if ! command -v npm >/dev/null; then
  DEBIAN_FRONTEND=noninteractive "${sudo_cmd[@]}" apt-get install -y -qq --no-install-recommends \
    nodejs npm
fi
web="$(dirname "$0")/../web"
if [[ ! -f $web/node_modules/.package-lock.json ||
      $web/package-lock.json -nt $web/node_modules/.package-lock.json ]]; then
  echo "setup: npm ci in web/"
  (cd "$web" && npm ci --no-audit --no-fund --loglevel=error)
fi
