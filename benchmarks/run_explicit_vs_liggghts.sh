#!/bin/sh
# Build bench_explicit (Release, Ninja) and run the explicit-route benchmark side by side with
# LIGGGHTS 3.8 on the same spheres, in one run (issue 3, "Benchmark").
#
#   benchmarks/run_explicit_vs_liggghts.sh [bench_explicit options]
#   e.g. benchmarks/run_explicit_vs_liggghts.sh --steps 20000 --repeat 3 --threads 1,2
#
# Environment: BUILD_DIR (default <source>/build-perf), JOBS (default 2).
# Works from any directory. Needs /usr/bin/liggghts (Debian package liggghts) and python3 for the
# LIGGGHTS half; pass --no-liggghts to time packrelax alone.
set -eu
SRC=$(cd "$(dirname "$0")/.." && pwd)
BUILD_DIR=${BUILD_DIR:-$SRC/build-perf}
JOBS=${JOBS:-2}
if [ ! -f "$BUILD_DIR/build.ninja" ]; then
  cmake -S "$SRC" -B "$BUILD_DIR" -G Ninja -DCMAKE_BUILD_TYPE=Release
fi
cmake --build "$BUILD_DIR" --target bench_explicit -j "$JOBS"
echo "load average: $(cat /proc/loadavg)"
PACKRELAX_SOURCE_DIR="$SRC" exec "$BUILD_DIR/benchmarks/bench_explicit" "$@"
