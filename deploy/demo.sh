#!/usr/bin/env bash
# The demo: installs what is missing, builds prserver and prclient, starts the
# server on the default SQLite file (data/policy-reuse.db) with the built-in
# office domain, fills the library with the paper's past tasks Omega_1..4 if
# it lacks them, submits the paper's new task Omega (goal 12,15) and follows
# its gains as they stream, then fetches the learned policy.
set -euo pipefail
cd "$(dirname "$0")/.."
bash deploy/setup.sh
bash deploy/build.sh prserver prclient web

mkdir -p data
port_file=data/prserver.port
http_port_file=data/prserver.http.port
rm -f "$port_file" "$http_port_file"
./build/server/prserver --db=data/policy-reuse.db --listen=127.0.0.1:0 --port_file="$port_file" \
  --http_listen=127.0.0.1:0 --http_port_file="$http_port_file" >data/prserver.log 2>&1 &
server_pid=$!
trap 'kill -TERM $server_pid 2>/dev/null; wait $server_pid 2>/dev/null || true' EXIT
for _ in $(seq 100); do [[ -s $port_file ]] && break; sleep 0.1; done
[[ -s $port_file ]] || { cat data/prserver.log; echo "demo: prserver did not start" >&2; exit 1; }
export PRSERVER_ADDRESS="127.0.0.1:$(cat "$port_file")"
prclient=./build/client/prclient
echo "== prserver is up at $PRSERVER_ADDRESS (log: data/prserver.log)"
echo "== the dashboard: http://127.0.0.1:$(cat "$http_port_file")/ (open it to watch the jobs live)"

# The past tasks of the paper, learned from scratch once and kept in the library.
goals=("18,14" "21,1" "1,1" "10,18")
for i in 1 2 3 4; do
  if ! $prclient policies get "omega$i" >/dev/null 2>&1; then
    echo "== learning past task Omega_$i (goal ${goals[i-1]}) from scratch"
    $prclient submit-task --domain office --goal "${goals[i-1]}" --from-scratch \
      --total-trials 5000 --seed "$i" --policy-id "omega$i" --follow >/dev/null
  fi
done
$prclient policies list --domain office

learned="omega-$(date +%Y%m%d-%H%M%S)"
echo "== Policy Reuse on the new task Omega (goal 12,15): selection, then reuse"
$prclient submit-task --domain office --goal 12,15 --seed 2006 --policy-id "$learned" --follow
echo "== the learned policy, now in the library"
$prclient policies get "$learned"
$prclient policies export "$learned" --format json --out "data/$learned.json"
echo "== its Q table: data/$learned.json"
