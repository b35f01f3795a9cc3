#!/usr/bin/env bash
# End-to-end test of prclient against a real prserver on a loopback port
# with a fresh database: every subcommand, both output formats, the exit
# code contract, and a watch that survives a server restart.
#
#   client_e2e_test.sh PRSERVER PRCLIENT
set -u
PRSERVER=$1
PRCLIENT=$2

WORK=$(mktemp -d)
SERVER_PID=
cleanup() {
  [[ -n $SERVER_PID ]] && kill "$SERVER_PID" 2>/dev/null && wait "$SERVER_PID" 2>/dev/null
  rm -rf "$WORK"
}
trap cleanup EXIT

PASSED=0
FAILED=0
pass() { PASSED=$((PASSED + 1)); }
fail() { FAILED=$((FAILED + 1)); echo "FAIL: $*" >&2; }

# start_server [PORT]: 0 (the default) lets the OS pick a free port.
start_server() {
  rm -f "$WORK/port"
  "$PRSERVER" --listen="127.0.0.1:${1:-0}" --db="$WORK/db.sqlite" --port_file="$WORK/port" \
    --workers=1 --log_level=warning >>"$WORK/server.log" 2>&1 &
  SERVER_PID=$!
  for _ in $(seq 100); do
    [[ -s $WORK/port ]] && break
    sleep 0.1
  done
  [[ -s $WORK/port ]] || { echo "prserver did not start:" >&2; cat "$WORK/server.log" >&2; exit 1; }
  PORT=$(cat "$WORK/port")
  export PRSERVER_ADDRESS=127.0.0.1:$PORT
}

# A clean stop exits 0; anything else (a crash, a sanitizer report in a
# sanitized build) fails the test.
stop_server() {
  kill -TERM "$SERVER_PID"
  wait "$SERVER_PID" 2>/dev/null
  local rc=$?
  SERVER_PID=
  if [[ $rc -eq 0 ]]; then pass; else fail "prserver exited with status $rc on SIGTERM"; fi
}

# run NAME EXPECTED_RC ARGS...: runs prclient, keeps stdout in $OUT and
# stderr in $ERR, and checks the exit code.
run() {
  local name=$1 want=$2
  shift 2
  "$PRCLIENT" "$@" >"$WORK/out" 2>"$WORK/err"
  local rc=$?
  OUT=$(cat "$WORK/out")
  ERR=$(cat "$WORK/err")
  if [[ $rc -eq $want ]]; then pass; else fail "$name: exit $rc, want $want; stderr: $ERR"; fi
}

# has NAME TEXT PATTERN: a fixed-string match.
has() {
  if grep -qF -- "$3" <<<"$2"; then pass; else fail "$1: no '$3' in: $2"; fi
}

start_server

# --- usage and connection errors -------------------------------------------
run "help" 0 --help
has "help footer" "$OUT" "10+N    RPC failed with gRPC status N"
run "no subcommand" 1
run "unknown flag" 1 jobs list --bogus
run "bad goal" 1 submit-task --domain office --goal 12
has "bad goal message" "$ERR" "prclient: expected a cell as x,y"
run "wrong collection" 1 jobs get policies/x
run "unreachable" 24 --server 127.0.0.1:1 --timeout 5 domains list
has "unreachable message" "$ERR" "prclient: UNAVAILABLE: "

# --- domains -----------------------------------------------------------------
run "domains list" 0 domains list
has "domains list header" "$OUT" "NAME             SIZE    STATES   BUILTIN   AGE"
has "domains list office" "$OUT" "domains/office   24x21   504      yes"
run "domains get json" 0 domains get office -o json
has "domains get json" "$OUT" '"numStates": 504'
printf '#####\n#...#\n#.#.#\n#...#\n#####\n' >"$WORK/tiny.map"
run "domains create" 0 domains create tiny --map-file "$WORK/tiny.map"
has "domains create" "$OUT" "domains/tiny created"
run "domains create again" 16 domains create tiny --map-file "$WORK/tiny.map"
has "already exists" "$ERR" "prclient: ALREADY_EXISTS: "
run "domains get missing" 15 domains get domains/nope
run "submit wall goal" 13 submit-task --domain tiny --goal 2,2
has "invalid argument" "$ERR" "prclient: INVALID_ARGUMENT: "
run "tiny job" 0 submit-task --domain tiny --goal 3,3 --from-scratch --total-trials 200 \
  --policy-id tiny-p --follow
run "domains delete in use" 19 domains delete tiny
run "policies delete" 0 policies delete policies/tiny-p
has "policies delete" "$OUT" "policies/tiny-p deleted"
# No RPC deletes a job, so tiny stays in use for good; delete a fresh one.
run "domains delete still in use" 19 domains delete tiny
run "domains create unused" 0 domains create tiny-two --map-file - <"$WORK/tiny.map"
run "domains delete" 0 domains delete domains/tiny-two
has "domains delete" "$OUT" "domains/tiny-two deleted"
run "domains get deleted" 15 domains get tiny-two

# --- reuse asked of an empty library: learned from scratch, and said -------
run "empty library" 0 submit-task --domain office --goal 3,3 --total-trials 50 --skip-library
has "empty library warning" "$ERR" "prclient: warning: the library has no policy of domains/office"
has "empty library name on stdout" "$OUT" "jobs/"
run "empty library job" 0 jobs get "$OUT"
has "empty library job warning" "$OUT" "Warning:"

# --- a job from scratch, then one reusing its policy ------------------------
run "scratch follow" 0 submit-task --domain office --goal 12,15 --from-scratch \
  --total-trials 400 --seed 7 --policy-id src --label room=b --follow
has "scratch submitted" "$OUT" " submitted"
has "scratch plain progress" "$OUT" "trial 100/400  SCRATCH  gain "
has "scratch last trial" "$OUT" "trial 400/400  SCRATCH"
has "scratch state" "$OUT" "State:           SUCCEEDED"
has "scratch learned" "$OUT" "Learned policy:  policies/src"
if grep -q $'\r' "$WORK/out"; then fail "carriage returns in non-TTY output"; else pass; fi

run "reuse follow" 0 submit-task --domain domains/office --goal 12,15 --goal 13,15 \
  --candidate src --total-trials 300 --selection-trials 50 --skip-library --follow
has "reuse candidate" "$OUT" "candidate policies/src  W="
has "reuse selected" "$OUT" "selected policies/src  W="
has "reuse phase" "$OUT" "REUSE  policies/src"
has "reuse chosen" "$OUT" "Chosen policy:   policies/src"
has "reuse scores" "$OUT" "(chosen)"
has "reuse skip library" "$OUT" "not stored (--skip-library)"

run "prq follow" 0 submit-task --domain office --goal 12,15 --candidate src --method prq \
  --tau-step 0.1 --total-trials 300 --library never --seed 3 --follow
has "prq candidates" "$OUT" "95% INTERVAL"
has "prq chosen" "$OUT" "(chosen)"
has "prq never" "$OUT" "not stored (never)"
run "bad method" 1 submit-task --domain office --goal 12,15 --method fancy
run "delta out of range" 13 submit-task --domain office --goal 12,15 --library novel --delta 2
has "delta out of range names the field" "$ERR" "spec.library_delta"

run "submit no follow" 0 submit-task --domain office --goal 3,3 --from-scratch \
  --total-trials 100 --request-id once
JOB=$OUT
has "submit prints name" "$JOB" "jobs/"
run "submit idempotent" 0 submit-task --domain office --goal 3,3 --from-scratch \
  --total-trials 100 --request-id once
if [[ $OUT == "$JOB" ]]; then pass; else fail "request id: $OUT != $JOB"; fi
run "submit json" 0 -o json submit-task --domain office --goal 3,3 --from-scratch \
  --total-trials 100 --skip-library
has "submit json" "$OUT" '"state": "JOB_STATE_QUEUED"'

# --- watch -------------------------------------------------------------------
run "watch plain" 0 watch "$JOB"
has "watch outcome" "$OUT" "State:           SUCCEEDED"
run "watch events" 0 watch "${JOB#jobs/}" --events
LINES=$(grep -c '^{"job":"'"$JOB"'","sequence":"' <<<"$OUT")
run "job json" 0 jobs get "$JOB" --output json
LAST=$(grep -o '"lastSequence": "[0-9]*"' <<<"$OUT" | grep -o '[0-9]*')
if [[ -n $LAST && $LINES -eq $LAST ]]; then pass; else fail "watch --events: $LINES lines, last_sequence $LAST"; fi
run "watch after" 0 watch "$JOB" --events --after $((LAST - 2))
if [[ $(wc -l <<<"$OUT") -eq 2 ]] && grep -q "\"sequence\":\"$((LAST - 1))\"" <<<"$OUT"; then
  pass
else
  fail "watch --after: $OUT"
fi
has "watch after ends with state" "$(tail -1 <<<"$OUT")" '"stateChange":{"state":"JOB_STATE_SUCCEEDED"'
run "watch missing" 15 watch jobs/999999
has "not found" "$ERR" "prclient: NOT_FOUND: "

# --- jobs ----------------------------------------------------------------------
run "jobs list" 0 jobs list
has "jobs list header" "$OUT" "NAME"
run "jobs list state" 0 jobs list --state succeeded -o json --page-size 1 --all
if [[ $(grep -c '"name": "jobs/' <<<"$OUT") -ge 4 ]]; then pass; else fail "jobs list --all: $OUT"; fi
run "jobs list one page" 0 jobs list --page-size 1 -o json
has "next page token" "$OUT" '"nextPageToken": "'
run "jobs list bad state" 1 jobs list --state done
run "jobs get" 0 jobs get "$JOB"
has "jobs get" "$OUT" "Trials:          K=100"

# Slow by construction (gamma 0: trials wander for up to H = 1000 steps), so
# it is still running when the cancel comes a second later.
run "long job" 0 submit-task --domain office --goal 5,5 --from-scratch --total-trials 1000000 \
  --gamma 0 --horizon 1000
LONG=$OUT
"$PRCLIENT" watch "$LONG" >"$WORK/cancel.out" 2>&1 &
WATCHER=$!
sleep 1
run "jobs cancel" 0 jobs cancel "$LONG"
wait $WATCHER
rc=$?
if [[ $rc -eq 2 ]]; then pass; else fail "watch of a cancelled job: exit $rc"; fi
has "cancelled outcome" "$(cat "$WORK/cancel.out")" "State:  CANCELLED"
run "jobs cancel again" 19 jobs cancel "$LONG"
run "watch cancelled" 2 watch "$LONG"

# --- policies ------------------------------------------------------------------
run "policies list" 0 policies list --label room=b
has "policies list" "$OUT" "policies/src   domains/office   12,15"
run "policies list goal" 0 policies list --goal 12,15 --domain office -o json
has "policies list goal" "$OUT" '"name": "policies/src"'
run "policies get full" 0 policies get src --full
has "greedy map" "$OUT" "Greedy policy:  ########################"
has "greedy goal" "$OUT" "G"
run "policies get json full" 0 -o json policies get src --full
has "q table values" "$OUT" '"qTable": {'
run "export binary" 0 policies export src --out "$WORK/src.bin"
has "export binary" "$OUT" "wrote policies/src to $WORK/src.bin (504 states, binary, 16148 bytes)"
if [[ $(head -c 4 "$WORK/src.bin") == PRQT ]]; then pass; else fail "binary export header"; fi
run "export json" 0 policies export src --format json --out "$WORK/src.json"
has "export json" "$(head -c 60 "$WORK/src.json")" '"format":"policy-reuse/q-table"'
"$PRCLIENT" policies export src --out - >"$WORK/stdout.bin"
if cmp -s "$WORK/src.bin" "$WORK/stdout.bin"; then pass; else fail "export to stdout differs"; fi
run "import binary" 0 policies import --domain office --goal 12,15 --file "$WORK/src.bin" \
  --policy-id from-bin --label src=bin
has "import binary" "$OUT" "policies/from-bin imported (measured gain "
run "import json" 0 -o json policies import --domain office --goal 12,15 \
  --file "$WORK/src.json" --policy-id policies/from-json --display-name "from json"
has "import json" "$OUT" '"displayName": "from json"'
run "import stdin" 0 policies import --domain office --goal 12,15 --file - <"$WORK/src.json"
run "reexport" 0 policies export from-json --out "$WORK/again.bin"
if cmp -s "$WORK/src.bin" "$WORK/again.bin"; then pass; else fail "import/export round trip differs"; fi
printf 'garbage' >"$WORK/bad.bin"
run "import garbage" 1 policies import --domain office --goal 1,1 --file "$WORK/bad.bin"
run "import missing file" 1 policies import --domain office --goal 1,1 --file "$WORK/nope"
run "import duplicate id" 16 policies import --domain office --goal 12,15 \
  --file "$WORK/src.bin" --policy-id from-bin
run "import wrong size" 13 policies import --domain office --goal 1,1 \
  --file <(printf '{"format":"policy-reuse/q-table","version":1,"q":[[0,0,0,0]]}')
run "policies get missing" 15 policies get nope
# The largest domain's table, 32 MiB (twice the server's default message
# limit), streams in and exports back byte for byte.
/usr/bin/python3 - "$WORK" <<'PY'
import array, struct, sys, zlib
n, work = 1024, sys.argv[1]
rows = ["#" * n] + ["#" + "." * (n - 2) + "#"] * (n - 2) + ["#" * n]
open(work + "/huge.map", "w").write("\n".join(rows) + "\n")
body = b"PRQT" + struct.pack("<III", 1, n * n, 4) + array.array("d", (i * 1e-7 for i in range(n * n * 4))).tobytes()
open(work + "/huge.bin", "wb").write(body + struct.pack("<I", zlib.crc32(body)))
PY
run "domains create huge" 0 domains create huge --map-file "$WORK/huge.map"
run "import huge" 0 policies import --domain huge --goal 5,5 --file "$WORK/huge.bin" \
  --policy-id huge-p
run "export huge" 0 policies export huge-p --out "$WORK/huge-again.bin"
if cmp -s "$WORK/huge.bin" "$WORK/huge-again.bin"; then pass; else fail "huge round trip differs"; fi
rm -f "$WORK/huge.bin" "$WORK/huge-again.bin"

# --- a watch that outlives the server ------------------------------------------
# The job is long enough to be running through the restart, and is
# cancelled once the watch has resumed, to keep the test short. gamma 0
# keeps the greedy policy a random walk away from the goal, so trials stay
# near H = 1000 steps and the job runs for minutes however fast the server
# streams (with the defaults it could end within seconds).
run "restart job" 0 submit-task --domain office --goal 20,4 --from-scratch --total-trials 1000000 \
  --gamma 0 --horizon 1000
RJOB=$OUT
"$PRCLIENT" watch "$RJOB" --events >"$WORK/restart.out" 2>"$WORK/restart.err" &
WATCHER=$!
# Stop only once the watch is streaming: a first connection that fails is
# an error, not a reconnect (a slow, sanitized prclient may take seconds).
for _ in $(seq 150); do
  [[ -s $WORK/restart.out ]] && break
  sleep 0.2
done
stop_server
start_server "$PORT"
for _ in $(seq 100); do
  grep -q "reconnecting after event" "$WORK/restart.err" && break
  sleep 0.1
done
# The last event stored before the stop. The resumed job first regenerates
# those (skipping them) and the watcher may still be in its reconnect
# backoff: wait up to 30 s (slow sanitized builds) for a newer event, so the
# cancel below comes after the job has caught up. Counting lines instead
# would be fooled by the watcher's buffered output of old events.
BEFORE=$("$PRCLIENT" jobs get "$RJOB" --output json | sed -n 's/.*"lastSequence": *"\([0-9]*\)".*/\1/p')
BEFORE=${BEFORE:-0}
last_sequence() {
  tail -n 1 "$WORK/restart.out" | sed -n 's/^{"job":"[^"]*","sequence":"\([0-9]*\)".*/\1/p'
}
AFTER=0
for _ in $(seq 150); do
  AFTER=$(last_sequence)
  AFTER=${AFTER:-0}
  [[ $AFTER -gt $BEFORE ]] && break
  sleep 0.2
done
if [[ $AFTER -gt $BEFORE ]]; then pass; else fail "no events after the restart"; fi
run "restart cancel" 0 jobs cancel "$RJOB"
wait $WATCHER
rc=$?
if [[ $rc -eq 2 ]]; then pass; else fail "watch across restart: exit $rc: $(cat "$WORK/restart.err")"; fi
has "reconnect note" "$(cat "$WORK/restart.err")" "reconnecting after event"
# Every sequence exactly once, in order.
if sed -n 's/^{"job":"[^"]*","sequence":"\([0-9]*\)".*/\1/p' "$WORK/restart.out" |
  awk 'NR != $1 { bad = 1 } END { exit bad || NR == 0 }'; then
  pass
else
  fail "watch across restart: events missing or repeated"
fi
has "restart ends" "$(tail -1 "$WORK/restart.out")" '"stateChange":{"state":"JOB_STATE_CANCELLED"'

# --- similarity ------------------------------------------------------------------
run "similarity submit" 0 similarity submit --domain office --policy src --trials 20 --runs 2 \
  --seed 1 --follow
has "similarity entry" "$OUT" "entry 1/1  W(policies/src, task of policies/src) = "
has "similarity table" "$OUT" "PI_i \\ OMEGA_j"
SJOB=$(sed -n 's/^\(jobs\/[0-9]*\) submitted$/\1/p' <<<"$OUT")
run "similarity show" 0 similarity show "$SJOB" --svg "$WORK/matrix.svg"
has "similarity show table" "$OUT" "W(Pi_i, Omega_j): mean gain of 20 trials"
has "similarity svg" "$(cat "$WORK/matrix.svg")" "<svg xmlns"
run "similarity show json" 0 similarity show "$SJOB" -o json
has "similarity json" "$OUT" '"runs": 2'
run "similarity zero trials" 13 similarity submit --domain office --policy src --trials 0
has "similarity zero trials message" "$ERR" "spec.similarity.trials"
run "similarity of a task job" 1 similarity show "$RJOB"
has "similarity of a task job message" "$ERR" "is not a similarity job"

stop_server
echo "client_e2e: $PASSED passed, $FAILED failed"
[[ $FAILED -eq 0 ]]
