#!/usr/bin/env bash
# Lints deploy/ without a container daemon or a cluster (CTest's deploy_lint):
#   - yamllint --strict on the Compose file and the Kubernetes manifests;
#   - check_manifests.py: the Dockerfile builds with CI's scripts only, the
#     flags passed to prserver exist, probes, Secrets, replicas, volumes;
#   - the runtime packages exist (apt-cache show) and provide every shared
#     library the built prserver and prclient load (readelf, dpkg -S);
#   - the HEALTHCHECK command against a real prserver: SERVING, then not;
#   - systemd-analyze verify on deploy/prserver.service.
# A missing linter (yamllint, systemd-analyze) skips its part, saying so,
# except with CI=true, where it fails.
#
# usage: deploy_lint.sh REPO_ROOT BUILD_DIR [SANITIZER]
set -euo pipefail
root=$1
build=$2
sanitizer=${3:-}
prserver=$build/server/prserver
tmp=$(mktemp -d)
server_pid=
cleanup() {
  if [[ -n $server_pid ]]; then kill "$server_pid" 2>/dev/null || true; fi
  rm -rf "$tmp"
}
trap cleanup EXIT
problems=0
fail() {
  echo "deploy_lint: $*" >&2
  problems=$((problems + 1))
}
missing_tool() {
  if [[ ${CI:-} == true ]]; then
    fail "$1 is not installed (deploy/setup.sh installs it)"
  else
    echo "deploy_lint: $1 is not installed; skipping $2"
  fi
}

if command -v yamllint >/dev/null; then
  yamllint -c "$root/deploy/yamllint.yaml" --strict "$root/deploy/docker/compose.yaml" \
    "$root/deploy/k8s" "$root/deploy/yamllint.yaml" || fail "yamllint found problems"
  "$prserver" --helpfull >"$tmp/helpfull" 2>&1 || true
  # yamllint's python3-yaml, for reading the manifests.
  python3 "$root/tests/deploy/check_manifests.py" "$root" "$tmp/helpfull" ||
    fail "check_manifests.py found problems"
else
  missing_tool yamllint "the YAML lint and the manifest checks"
fi

# The runtime packages: they exist, and they (with the base image's)
# provide every library the binaries need.
if [[ -n $sanitizer ]]; then
  echo "deploy_lint: a $sanitizer build links other libraries than the image's; skipping the runtime packages"
else
  python3 "$root/tests/deploy/check_runtime_packages.py" "$root/deploy/docker/runtime-packages.txt" \
    "$prserver" "$build/client/prclient" || fail "check_runtime_packages.py found problems"
fi

# The HEALTHCHECK's command, against a real prserver on a free port.
health=$(sed -n 's/.*CMD \["prserver", "health", "--address=\([^"]*\)"\].*/\1/p' \
  "$root/deploy/docker/Dockerfile")
[[ $health == 127.0.0.1:50051 ]] || fail "the HEALTHCHECK does not probe 127.0.0.1:50051: '$health'"
"$prserver" --db="$tmp/health.db" --listen=127.0.0.1:0 --port_file="$tmp/port" \
  --log_level=warning >"$tmp/server.log" 2>&1 &
server_pid=$!
for _ in $(seq 100); do
  [[ -s $tmp/port ]] && break
  sleep 0.05
done
port=$(cat "$tmp/port" 2>/dev/null || true)
if [[ -z $port ]]; then
  fail "prserver did not start: $(cat "$tmp/server.log")"
else
  out=$("$prserver" health --address="127.0.0.1:$port") || fail "prserver health failed: $out"
  [[ $out == *SERVING ]] || fail "prserver health printed '$out'"
  "$prserver" health --address="127.0.0.1:$port" --service=policyreuse.v1.PolicyReuse >/dev/null ||
    fail "prserver health of the API failed"
  kill -TERM "$server_pid"
  wait "$server_pid" || fail "prserver exited with $? on SIGTERM"
  server_pid=
  if "$prserver" health --address="127.0.0.1:$port" --timeout=1 >/dev/null 2>&1; then
    fail "prserver health succeeded with no server"
  fi
fi

# The unit, with its ExecStart pointing at the built binary (verify checks
# that it exists).
if command -v systemd-analyze >/dev/null; then
  sed "s#/usr/local/bin/prserver#$(realpath "$prserver")#" "$root/deploy/prserver.service" \
    >"$tmp/prserver.service"
  systemd-analyze verify "$tmp/prserver.service" || fail "systemd-analyze verify failed"
else
  missing_tool systemd-analyze "the systemd unit's check"
fi

if ((problems)); then
  echo "deploy_lint: $problems problems" >&2
  exit 1
fi
echo "deploy_lint: ok"
