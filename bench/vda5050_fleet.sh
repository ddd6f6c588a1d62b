#!/usr/bin/env bash
# VDA 5050 at fleet scale: N simulated vehicles (`fleetpick agv-sim`, default
# 1000) publishing state at 1 Hz through one mosquitto, for D seconds
# (default 30). Prints each process's CPU (utime+stime from /proc/PID/stat
# over the measuring window, as % of one core) and its RSS at the end.
#
#   bench/vda5050_fleet.sh [-n VEHICLES] [-d SECONDS] [-b FLEETPICK_BIN] [-s] [-m]
#                          [-- AGV_SIM_ARGS...]
#
# -s adds a subscriber to every vehicle's state (mosquitto_sub, output
# discarded), so the broker fans the states out as it would to a master.
# -m adds the master: `fleetpick serve --robots vda5050` with robots.count =
# VEHICLES, 300 simulated pickers and demo orders at 30,000 orders/h, the
# site clock and agv-sim at --speed 5 (so robots drive, dwell, get picked and
# skip while each vehicle still sends its state once a wall second). It
# prints the master's CPU and RSS with the others, its event=vda_summary
# (state-to-decision and publish latencies) and agv-sim's command latency
# (the master's publish to the vehicle's receipt).
#
# Loopback only; it starts its own mosquitto on a free port with a temp conf
# (max_connections -1, ulimit -n raised to the hard limit) and stops every
# process it started on exit, also on Ctrl-C. Bounded: warm-up (until all
# vehicles are online, at most 120 s) + D seconds + shutdown.
#
# A further process (e.g. the master, `fleetpick serve --robots vda5050`)
# goes in with start_measured NAME PID after the vehicles are online:
# every measured process is sampled the same way (sample_pid).
set -euo pipefail

vehicles=1000
duration=30
bin=""
subscriber=0
master=0
while [[ $# -gt 0 ]]; do
  case "$1" in
    -n) vehicles="$2"; shift 2 ;;
    -d) duration="$2"; shift 2 ;;
    -b) bin="$2"; shift 2 ;;
    -s) subscriber=1; shift ;;
    -m) master=1; shift ;;
    --) shift; break ;;
    -h|--help) sed -n '2,27p' "$0"; exit 0 ;;
    *) echo "vda5050_fleet.sh: unknown option $1 (see --help)" >&2; exit 2 ;;
  esac
done
extra_args=("$@")
root="$(cd "$(dirname "$0")/.." && pwd)"
if [[ -z "$bin" ]]; then
  for b in "$root/build/release/apps/fleetpick/fleetpick" "$root/build/h1/apps/fleetpick/fleetpick"; do
    if [[ -x "$b" ]]; then bin="$b"; break; fi
  done
fi
[[ -x "$bin" ]] || { echo "vda5050_fleet.sh: no fleetpick binary (-b PATH)" >&2; exit 2; }
mosquitto_bin="$(command -v mosquitto || echo /usr/sbin/mosquitto)"
[[ -x "$mosquitto_bin" ]] || { echo "vda5050_fleet.sh: mosquitto not found" >&2; exit 2; }

# One file descriptor per vehicle in both processes, plus a few.
ulimit -n "$(ulimit -Hn)"
if (( $(ulimit -n) < vehicles + 64 )); then
  echo "vda5050_fleet.sh: ulimit -n is $(ulimit -n), below $vehicles vehicles + 64" >&2
  exit 2
fi

tmp="$(mktemp -d -t fleetpick-vda-bench.XXXXXX)"
pids=()
# Running, not a zombie waiting for this shell to reap it.
alive() { [[ -r "/proc/$1/stat" ]] && [[ "$(awk '{ sub(/^.*\) /, ""); print $1 }' "/proc/$1/stat" 2>/dev/null)" != Z ]]; }
# SIGTERM, then SIGKILL after 10 s.
stop_pid() {
  kill -TERM "$1" 2>/dev/null || return 0
  for _ in $(seq 100); do alive "$1" || break; sleep 0.1; done
  kill -KILL "$1" 2>/dev/null || true
  wait "$1" 2>/dev/null || true
}
cleanup() {
  local p
  for p in "${pids[@]}"; do stop_pid "$p"; done
  [[ -n "${FLEETPICK_BENCH_KEEP:-}" ]] && cp -r "$tmp" "$FLEETPICK_BENCH_KEEP"
  rm -rf "$tmp"
}
trap cleanup EXIT
trap 'exit 130' INT TERM

free_port() {
  python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1",0)); print(s.getsockname()[1])'
}

# --- sampling (any PID) ---------------------------------------------------
ticks_per_s="$(getconf CLK_TCK)"
# utime+stime in clock ticks (fields 14 and 15; the comm field may hold
# spaces, so count from after its closing parenthesis).
cpu_ticks() { awk '{ sub(/^.*\) /, ""); print $12 + $13 }' "/proc/$1/stat"; }
rss_kib() { awk '/^VmRSS:/ { print $2 }' "/proc/$1/status"; }
threads_of() { awk '/^Threads:/ { print $2 }' "/proc/$1/status"; }
declare -A start_ticks=()
declare -A names=()
measured=()
start_measured() {  # NAME PID
  names[$2]="$1"
  measured+=("$2")
  start_ticks[$2]="$(cpu_ticks "$2")"
}
sample_pid() {  # PID SECONDS -> "NAME cpu X% of one core, RSS Y MiB, T threads"
  local pid="$1" secs="$2" now
  now="$(cpu_ticks "$pid")"
  awk -v n="${names[$pid]}" -v a="${start_ticks[$pid]}" -v b="$now" -v hz="$ticks_per_s" \
      -v s="$secs" -v rss="$(rss_kib "$pid")" -v th="$(threads_of "$pid")" \
      'BEGIN { printf "%-10s cpu %6.1f%% of one core, RSS %7.1f MiB, %d threads\n",
               n, 100 * (b - a) / hz / s, rss / 1024, th }'
}

# --- the broker -------------------------------------------------------------
port="$(free_port)"
cat > "$tmp/mosquitto.conf" <<EOF
listener $port 127.0.0.1
allow_anonymous true
max_connections -1
persistence false
log_dest stderr
log_type error
log_type warning
log_type notice
log_type information
EOF
"$mosquitto_bin" -c "$tmp/mosquitto.conf" 2> "$tmp/mosquitto.log" &
mosq_pid=$!
pids+=("$mosq_pid")
# Ready once it logs "running" (after binding).
for _ in $(seq 100); do
  if grep -q " running" "$tmp/mosquitto.log"; then break; fi
  alive "$mosq_pid" || { cat "$tmp/mosquitto.log" >&2; exit 1; }
  sleep 0.1
done
grep -q " running" "$tmp/mosquitto.log" || { echo "vda5050_fleet.sh: mosquitto did not start" >&2; exit 1; }

# --- a state subscriber (-s) --------------------------------------------------
if (( subscriber )); then
  mosquitto_sub -h 127.0.0.1 -p "$port" -t 'uagv/v2/+/+/state' -q 0 > /dev/null &
  sub_pid=$!
  pids+=("$sub_pid")
fi

# --- the master (-m) -------------------------------------------------------
speed_args=()
if (( master )); then
  "$bin" serve --robots vda5050 --vda-broker "127.0.0.1:$port" --port 0 \
    --state-dir "$tmp/state" --set "robots.count=$vehicles" --set pickers.count=300 \
    --set orders.rate_per_hour=30000 --speed 5 --vda-state-timeout 10s \
    > "$tmp/serve.out" 2> "$tmp/serve.log" &
  serve_pid=$!
  pids+=("$serve_pid")
  for _ in $(seq 600); do
    if grep -q "listening on" "$tmp/serve.out"; then break; fi
    alive "$serve_pid" || { tail -20 "$tmp/serve.log" >&2; exit 1; }
    sleep 0.1
  done
  grep -q "listening on" "$tmp/serve.out" || { echo "vda5050_fleet.sh: serve did not start" >&2; exit 1; }
  speed_args=(--speed 5 --pickers master)
fi

# --- the vehicles -----------------------------------------------------------
"$bin" agv-sim --broker "127.0.0.1:$port" --robots "$vehicles" --state-interval 1 \
  "${speed_args[@]}" "${extra_args[@]}" > "$tmp/agv-sim.log" 2>&1 &
sim_pid=$!
pids+=("$sim_pid")
t_start=$(date +%s.%N)
online=0
for _ in $(seq 1200); do
  if grep -q "vehicles online" "$tmp/agv-sim.log"; then online=1; break; fi
  alive "$sim_pid" || break
  sleep 0.1
done
if (( ! online )); then
  echo "vda5050_fleet.sh: agv-sim did not get $vehicles vehicles online:" >&2
  tail -20 "$tmp/agv-sim.log" >&2; tail -5 "$tmp/mosquitto.log" >&2
  exit 1
fi
t_online=$(date +%s.%N)
echo "vda5050_fleet.sh: $vehicles vehicles online after $(awk -v a="$t_start" -v b="$t_online" 'BEGIN{printf "%.1f", b-a}') s; measuring ${duration} s"

# --- the window -------------------------------------------------------------
start_measured agv-sim "$sim_pid"
start_measured mosquitto "$mosq_pid"
if (( subscriber )); then start_measured subscriber "$sub_pid"; fi
if (( master )); then
  # The robots come in with their first states: wait until all are back.
  for _ in $(seq 600); do
    (( $(grep -c "event=vda_robot_back" "$tmp/serve.log" || true) >= vehicles )) && break
    sleep 0.1
  done
  echo "vda5050_fleet.sh: master: $(grep -c "event=vda_robot_back" "$tmp/serve.log" || true) robots in service"
  start_measured serve "$serve_pid"
fi
t0=$(date +%s.%N)
sleep "$duration"
t1=$(date +%s.%N)
window=$(awk -v a="$t0" -v b="$t1" 'BEGIN{print b-a}')
echo "vda5050_fleet.sh: $vehicles vehicles, state every 1 s, window ${window%.*} s:"
for p in "${measured[@]}"; do sample_pid "$p" "$window"; done

# Stop agv-sim first (it says goodbye to the broker), then print its summary.
t_stop=$(date +%s.%N)
stop_pid "$sim_pid"
echo "vda5050_fleet.sh: agv-sim stopped in $(awk -v a="$t_stop" -v b="$(date +%s.%N)" 'BEGIN{printf "%.1f", b-a}') s"
grep -E "^agv-sim: (done|command latency)" "$tmp/agv-sim.log" || tail -5 "$tmp/agv-sim.log"
if (( master )); then
  stop_pid "$serve_pid"
  grep -o "event=vda_summary.*" "$tmp/serve.log" || tail -5 "$tmp/serve.log"
  echo "vda5050_fleet.sh: master: $(grep -c "event=pick_confirmed" "$tmp/serve.log" || true) picks, $(grep -c "event=skip " "$tmp/serve.log" || true) skips, $(grep -c "event=vda_robot_lost" "$tmp/serve.log" || true) robots lost"
fi
# Connections the broker saw go wrong (0 on a healthy run).
echo "vda5050_fleet.sh: broker: $(grep -c 'exceeded timeout' "$tmp/mosquitto.log" || true) keepalive timeouts, $(grep -c 'closed its connection\|Socket error' "$tmp/mosquitto.log" || true) connections lost, $(grep -c 'New client connected' "$tmp/mosquitto.log" || true) connects"
