#!/usr/bin/env bash
# The Python or Node.js example client, generated from proto/ alone, against
# a real prserver: it must submit a task, stream its gains, see the job
# succeed, and export the learned policy and stream it back in.
#
#   other_languages_test.sh PRSERVER python|node
# Exits 77 (skipped) for node when its npm packages cannot be installed.
set -u
PRSERVER=$1
LANGUAGE=$2
ROOT=$(cd "$(dirname "$0")/../.." && pwd)
WORK=$(mktemp -d)
SERVER_PID=
cleanup() {
  [[ -n $SERVER_PID ]] && kill "$SERVER_PID" 2>/dev/null && wait "$SERVER_PID" 2>/dev/null
  rm -rf "$WORK"
}
trap cleanup EXIT

if [[ $LANGUAGE == node ]]; then
  command -v node >/dev/null && command -v npm >/dev/null || { echo "SKIPPED: no node/npm"; exit 77; }
  if [[ ! -d $ROOT/client/node/node_modules/@grpc/grpc-js ]]; then
    (cd "$ROOT/client/node" && npm ci --silent --no-audit --no-fund) ||
      { echo "SKIPPED: npm ci failed (no registry?)"; exit 77; }
  fi
fi

"$PRSERVER" --listen=127.0.0.1:0 --db="$WORK/db.sqlite" --port_file="$WORK/port" \
  --log_level=warning >"$WORK/server.log" 2>&1 &
SERVER_PID=$!
for _ in $(seq 100); do [[ -s $WORK/port ]] && break; sleep 0.1; done
[[ -s $WORK/port ]] || { cat "$WORK/server.log"; echo "FAIL: prserver did not start"; exit 1; }
ADDRESS=127.0.0.1:$(cat "$WORK/port")

case $LANGUAGE in
  python) /usr/bin/python3 "$ROOT/client/python/prclient_example.py" --server "$ADDRESS" >"$WORK/out" 2>&1 ;;
  node) node "$ROOT/client/node/example.js" --server "$ADDRESS" >"$WORK/out" 2>&1 ;;
esac
code=$?
cat "$WORK/out"
passed=0
failed=0
check() { if eval "$1"; then passed=$((passed + 1)); else failed=$((failed + 1)); echo "FAIL: $2"; fi; }
check '[[ $code -eq 0 ]]' "the $LANGUAGE example exited $code"
check 'grep -q JOB_STATE_SUCCEEDED "$WORK/out"' "the job did not end JOB_STATE_SUCCEEDED"
check '[[ $(grep -c "trial" "$WORK/out") -ge 10 ]]' "fewer than 10 trial lines streamed"
check 'grep -q "re-imported: .*checksum matches" "$WORK/out"' \
  "the learned policy did not export and stream back in with the same checksum"
echo "$passed passed, $failed failed"
[[ $failed -eq 0 ]]
