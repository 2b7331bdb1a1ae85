#!/bin/sh
# Explicit-route threads on a shared machine: wall time of N DEM steps with 1 and with 2 threads,
# each measured on the machine as it is ("as is") and while a busy-loop process keeps one core busy
# (as another user's job would). The busy loop is `sh -c 'while :; do :; done'` pinned to the last
# core with taskset (unpinned when taskset is missing); it is started before and killed after each
# timed run, and bounded by `timeout` in any case.
#
#   benchmarks/bench_contention.sh [REPEAT]        (default 3)
#   BINARIES="/path/old/packrelax /path/new/packrelax" benchmarks/bench_contention.sh 3
#
# Workload: data/poured_cylinder_10k_tomo.csv --length-unit d --diameter 1 (10 000 spheres, default
# 4 d shell: 2 836 mobile), --max-steps STEPS (default 3000), explicit route; the time is the DEM
# loop's own wall_seconds from summary.json (reading, set-up and writing excluded). Several binaries
# are interleaved run by run, so that they see the same load. Prints one line per run, the best and
# median of REPEAT per case, and the load average (1 min) at every run: other users' load is not
# controlled, so compare binaries within one invocation.
# Environment: BINARIES (default <source>/build/src/app/packrelax), STEPS, OUT_DIR (default a temp dir),
# CASES (default "as_is busy").
set -eu
SRC=$(cd "$(dirname "$0")/.." && pwd)
BINARIES=${BINARIES:-$SRC/build/src/app/packrelax}
STEPS=${STEPS:-3000}
REPEAT=${1:-3}
CASES=${CASES:-as_is busy}
OUT_DIR=${OUT_DIR:-$(mktemp -d)}
mkdir -p "$OUT_DIR"
for b in $BINARIES; do [ -x "$b" ] || { echo "no packrelax binary at $b" >&2; exit 2; }; done
CORES=$(nproc)
LAST=$((CORES - 1))
BUSY=""

busy_start() {
  if command -v taskset >/dev/null 2>&1; then
    timeout 900 taskset -c "$LAST" sh -c 'while :; do :; done' &
  else
    timeout 900 sh -c 'while :; do :; done' &
  fi
  BUSY=$!
  sleep 0.2
}
busy_stop() {
  [ -n "$BUSY" ] || return 0
  kill "$BUSY" 2>/dev/null || true
  wait "$BUSY" 2>/dev/null || true
  BUSY=""
}
trap busy_stop EXIT INT TERM

# run BINARY THREADS -> prints the loop's wall seconds
run() {
  dir="$OUT_DIR/run"
  rm -rf "$dir"
  "$1" relax "$SRC/data/poured_cylinder_10k_tomo.csv" --length-unit d --diameter 1 --mode explicit \
    --max-steps "$STEPS" --threads "$2" -o "$dir" >/dev/null 2>"$OUT_DIR/stderr" || true
  python3 -c "import json,sys; print(json.load(open(sys.argv[1]))['performance']['wall_seconds'])" "$dir/summary.json"
}

stats() {  # best and median of a file of numbers
  sort -g "$1" | awk '{a[NR]=$1} END {m=(NR%2)?a[(NR+1)/2]:(a[NR/2]+a[NR/2+1])/2; printf "best %.3f s, median %.3f s", a[1], m}'
}

echo "machine: $CORES cores; load before: $(cut -d' ' -f1-3 /proc/loadavg); $STEPS steps; $REPEAT repeats"
k=1
while [ "$k" -le "$REPEAT" ]; do
  for c in $CASES; do
    [ "$c" = busy ] && busy_start
    n=0
    for b in $BINARIES; do
      n=$((n + 1))
      for t in 1 2; do
        s=$(run "$b" "$t")
        echo "$s" >> "$OUT_DIR/times_${c}_${n}_$t"
        echo "run $k  $c  binary $n  threads $t: $s s  (load $(cut -d' ' -f1 /proc/loadavg))"
      done
    done
    [ "$c" = busy ] && busy_stop
  done
  k=$((k + 1))
done
n=0
for b in $BINARIES; do
  n=$((n + 1))
  echo "binary $n: $b"
  for c in $CASES; do
    for t in 1 2; do echo "  $c, $t thread(s): $(stats "$OUT_DIR/times_${c}_${n}_$t")"; done
  done
done
echo "load after: $(cut -d' ' -f1-3 /proc/loadavg)"
