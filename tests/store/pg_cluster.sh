#!/usr/bin/env bash
# A throwaway PostgreSQL 15 cluster for the store tests (docs/testing.md).
#   pg_cluster.sh start DIR [--durable]
#                             initdb in DIR/data, start on a free loopback port
#                             with its unix socket in DIR; writes DIR/port
#                             (--durable: fsync and full_page_writes on, for
#                             benchmarks; scripts/bench)
#   pg_cluster.sh stop DIR    stop it and remove DIR
#   pg_cluster.sh restart DIR pg_ctl restart -m fast (same port); returns once
#                             it accepts connections again
#   pg_cluster.sh halt DIR    stop the server (-m fast), keep DIR
#   pg_cluster.sh resume DIR  start a halted server again on the same port
# restart and halt end every session: the store tests of a lost connection
# run them on a cluster of their own, never the shared fixture's.
# initdb refuses to run as root, so as root the server runs as `postgres`.
# Durability settings are the test's own (fsync=off) unless --durable: the
# tests check the store's contract, not the disk; the store itself asks for
# synchronous_commit. resume starts with the options of the last start.
set -euo pipefail
usage="usage: pg_cluster.sh start|stop|restart|halt|resume DIR (start DIR --durable)"
cmd=${1:?$usage}
dir=${2:?$usage}
durability="-c fsync=off -c full_page_writes=off"
case "${3:-}" in
  "") ;;
  --durable)
    if [ "$cmd" != start ]; then echo "pg_cluster: --durable is an option of start only" >&2; exit 2; fi
    durability="-c fsync=on -c full_page_writes=on"
    ;;
  *) echo "pg_cluster: unknown option '$3' (expected --durable); $usage" >&2; exit 2 ;;
esac

# Nothing was started (e.g. no PostgreSQL here): stop has nothing to do, and
# must not fail a second time for the missing binaries.
if [ "$cmd" = stop ] && [ ! -d "$dir/data" ]; then
  rm -rf "$dir"
  exit 0
fi

bindir=$(pg_config --bindir 2>/dev/null || true)
if [ ! -x "$bindir/initdb" ]; then bindir=/usr/lib/postgresql/15/bin; fi
if [ ! -x "$bindir/initdb" ]; then
  echo "pg_cluster: no initdb (looked in \$(pg_config --bindir) and $bindir); run scripts/setup (installs postgresql)" >&2
  exit 1
fi

run() {
  if [ "$(id -u)" -eq 0 ]; then runuser -u postgres -- "$@"; else "$@"; fi
}

case "$cmd" in
  start)
    if [ -f "$dir/port" ] && run "$bindir/pg_ctl" -D "$dir/data" status >/dev/null 2>&1; then
      echo "pg_cluster: already running on 127.0.0.1:$(cat "$dir/port")"
      exit 0
    fi
    rm -rf "$dir"
    mkdir -p "$dir"
    if [ "$(id -u)" -eq 0 ]; then chown postgres: "$dir"; fi
    if ! run "$bindir/initdb" -D "$dir/data" -U postgres --auth=trust --no-sync -E UTF8 \
        --locale=C >"$dir/initdb.log" 2>&1; then
      echo "pg_cluster: initdb failed:" >&2
      cat "$dir/initdb.log" >&2
      exit 1
    fi
    # A port nobody listens on: try random ones, postgres refuses a taken one.
    for _ in 1 2 3 4 5 6 7 8 9 10; do
      port=$((20000 + RANDOM % 40000))
      if run "$bindir/pg_ctl" -D "$dir/data" -l "$dir/server.log" -w -t 60 \
          -o "-p $port -k $dir -c listen_addresses=127.0.0.1 $durability" \
          start >/dev/null 2>&1; then
        echo "$port" >"$dir/port"
        echo "$durability" >"$dir/durability"
        echo "pg_cluster: PostgreSQL $("$bindir/postgres" --version | awk '{print $3}') on 127.0.0.1:$port, data in $dir/data ($durability)"
        exit 0
      fi
    done
    echo "pg_cluster: could not start PostgreSQL; its log:" >&2
    cat "$dir/server.log" >&2 || true
    exit 1
    ;;
  stop)
    if [ -d "$dir/data" ]; then
      run "$bindir/pg_ctl" -D "$dir/data" -m immediate -w stop >/dev/null 2>&1 || true
    fi
    rm -rf "$dir"
    ;;
  restart | halt | resume)
    if [ ! -f "$dir/port" ] || [ ! -d "$dir/data" ]; then
      echo "pg_cluster: no cluster in $dir (expected $dir/port and $dir/data; run start first)" >&2
      exit 1
    fi
    case "$cmd" in
      # pg_ctl restart reuses the options of the last start (postmaster.opts): the port too.
      restart) ctl=(-m fast -w -t 60 restart) ;;
      halt) ctl=(-m fast -w -t 60 stop) ;;
      resume)
        if [ -f "$dir/durability" ]; then durability=$(cat "$dir/durability"); fi
        ctl=(-w -t 60 -o "-p $(cat "$dir/port") -k $dir -c listen_addresses=127.0.0.1 $durability" start)
        ;;
    esac
    if ! run "$bindir/pg_ctl" -D "$dir/data" -l "$dir/server.log" "${ctl[@]}" >/dev/null 2>&1; then
      echo "pg_cluster: $cmd failed; its log:" >&2
      tail -n 20 "$dir/server.log" >&2 || true
      exit 1
    fi
    ;;
  *)
    echo "pg_cluster: expected start, stop, restart, halt or resume, got '$cmd'" >&2
    exit 2
    ;;
esac
