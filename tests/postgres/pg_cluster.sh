#!/usr/bin/env bash
# A private PostgreSQL cluster for the tests: CTest starts it before the
# tests that need it (FIXTURES_SETUP postgres) and stops it after them
# (FIXTURES_CLEANUP), so it costs one initdb and one start a test run.
#
#   pg_cluster.sh start STATE_DIR   initdb in a temp dir, pg_ctl start on a
#                                   free loopback port; STATE_DIR/uri gets
#                                   postgresql://prtest@127.0.0.1:PORT and
#                                   STATE_DIR/pgpass the password (scram).
#   pg_cluster.sh restart STATE_DIR pg_ctl restart -m fast: every session
#                                   ends, as in a database restart.
#   pg_cluster.sh down STATE_DIR    pg_ctl stop -m immediate: the server
#                                   dies as in a crash (no checkpoint,
#                                   crash recovery at the next start).
#   pg_cluster.sh up STATE_DIR      starts it again, on the same port.
#   pg_cluster.sh stop STATE_DIR    pg_ctl stop, and the temp dir removed.
#
# initdb refuses to run as root, so as root the cluster is the postgres
# user's (runuser). The cluster trades durability for speed (fsync off):
# it holds test data only. Without PostgreSQL's binaries, start writes
# STATE_DIR/missing and succeeds (the tests then skip, saying why) unless
# CI=true, where that is a failure.
set -euo pipefail
cmd=${1:?usage: pg_cluster.sh start|restart|down|up|stop STATE_DIR}
state=${2:?usage: pg_cluster.sh start|restart|down|up|stop STATE_DIR}

find_bindir() {
  local d
  for d in ${PG_BINDIR:-} $(ls -d /usr/lib/postgresql/*/bin 2>/dev/null | sort -V -r); do
    if [[ -x $d/initdb && -x $d/pg_ctl ]]; then
      echo "$d"
      return 0
    fi
  done
  return 1
}

as_postgres=()
if [[ $(id -u) -eq 0 ]]; then as_postgres=(runuser -u postgres --); fi

stop() {
  [[ -f $state/datadir ]] || return 0
  local data bindir
  data=$(cat "$state/datadir")
  bindir=$(cat "$state/bindir")
  "${as_postgres[@]}" "$bindir/pg_ctl" -D "$data/db" -m fast -w stop >/dev/null 2>&1 || true
  rm -rf "$data"
  rm -f "$state/datadir" "$state/uri" "$state/options"
}

# Starts the cluster of $data with the options in $1; fails quietly.
start_with() {
  "${as_postgres[@]}" "$bindir/pg_ctl" -D "$data/db" -l "$data/server.log" -w -t 60 -o "$1" \
    start >/dev/null
}

case $cmd in
  start)
    stop
    rm -rf "$state"
    mkdir -p "$state"
    if ! bindir=$(find_bindir); then
      msg="PostgreSQL's server binaries (initdb, pg_ctl under /usr/lib/postgresql/*/bin) are not installed: apt-get install postgresql (bash deploy/setup.sh does)"
      if [[ ${CI:-} == true ]]; then
        echo "pg_cluster: $msg" >&2
        exit 1
      fi
      echo "$msg" >"$state/missing"
      echo "pg_cluster: $msg; the PostgreSQL tests will be skipped"
      exit 0
    fi
    data=$(mktemp -d /tmp/prpg-XXXXXX)
    echo "$data" >"$state/datadir"
    echo "$bindir" >"$state/bindir"
    password=$(head -c 18 /dev/urandom | od -An -tx1 | tr -d ' \n')
    printf '%s\n' "$password" >"$data/pwfile"
    if ((${#as_postgres[@]})); then chown -R postgres: "$data"; fi
    "${as_postgres[@]}" "$bindir/initdb" -D "$data/db" -U prtest --pwfile="$data/pwfile" \
      --auth-local=trust --auth-host=scram-sha-256 -E UTF8 --no-sync >"$data/initdb.log" 2>&1 || {
      cat "$data/initdb.log" >&2
      exit 1
    }
    rm -f "$data/pwfile"
    started=0
    for attempt in 1 2 3 4 5; do
      port=$(python3 -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')
      options="-p $port -c listen_addresses=127.0.0.1 -c unix_socket_directories=$data -c fsync=off -c synchronous_commit=off -c full_page_writes=off -c max_connections=300"
      if start_with "$options"; then
        echo "$options" >"$state/options"
        started=1
        break
      fi
    done
    if ((!started)); then
      echo "pg_cluster: PostgreSQL did not start; its log:" >&2
      cat "$data/server.log" >&2 || true
      exit 1
    fi
    (
      umask 077
      printf '127.0.0.1:%s:*:prtest:%s\n' "$port" "$password" >"$state/pgpass"
    )
    echo "postgresql://prtest@127.0.0.1:$port" >"$state/uri"
    echo "pg_cluster: PostgreSQL $("$bindir/pg_ctl" --version | awk '{print $3}') on 127.0.0.1:$port (data in $data)"
    ;;
  restart)
    data=$(cat "$state/datadir")
    bindir=$(cat "$state/bindir")
    "${as_postgres[@]}" "$bindir/pg_ctl" -D "$data/db" -l "$data/server.log" -m fast -w -t 60 \
      restart >/dev/null
    echo "pg_cluster: restarted"
    ;;
  down)
    data=$(cat "$state/datadir")
    bindir=$(cat "$state/bindir")
    "${as_postgres[@]}" "$bindir/pg_ctl" -D "$data/db" -m immediate -w -t 60 stop >/dev/null
    echo "pg_cluster: down (immediate stop)"
    ;;
  up)
    data=$(cat "$state/datadir")
    bindir=$(cat "$state/bindir")
    start_with "$(cat "$state/options")" || {
      echo "pg_cluster: PostgreSQL did not start again; its log:" >&2
      tail -n 30 "$data/server.log" >&2 || true
      exit 1
    }
    echo "pg_cluster: up"
    ;;
  stop)
    stop
    echo "pg_cluster: stopped"
    ;;
  *)
    echo "usage: pg_cluster.sh start|restart|down|up|stop STATE_DIR" >&2
    exit 2
    ;;
esac
