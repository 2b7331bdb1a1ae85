#!/bin/sh
# Build bench_routes (Release, Ninja) and compare the explicit, implicit and hybrid routes on the
# shipped beds, frictional (the material's mu) and frictionless, in one run (issue 4, "Benchmark"):
#
#   cylinder  data/voropp_cylinder_tomo.csv (--length-unit d --diameter 1): the tomography-like
#             Voro++ cylinder, default 4 d shell, 155 mobile / 2 145 fixed; the quick bed
#   poured    data/poured_cylinder_10k_tomo.csv (--length-unit d --diameter 1): the shipped 10 000-sphere
#             poured and perturbed cylinder (the README's sample), default 4 d shell: 2 888 mobile
#   poured7k  the same file with --shell 1.4: 6 980 mobile (the paper's size), 3 020 fixed
#   pg        data/pg_10000_periodic.txt (--length-unit d --diameter 1 --container box): 10 000
#             spheres; mobile = centres at least 4 d inside the centres' bounding box (2 169 mobile,
#             7 831 fixed), the workload of run_explicit_vs_liggghts.sh. The CLI's default `--shell 4`
#             measures the clearance from the fitted walls (half a diameter outside the outer centres)
#             and from rough floor/top height functions and selects 2 695 mobile on this file, so the
#             box is given explicitly (computed below from the file). Not gravity-stable as made
#             (a jammed packing without gravity), so the routes face a real rearrangement.
#
#   benchmarks/run_routes.sh [bench_routes driver options]
#   e.g. benchmarks/run_routes.sh --budget-seconds 120 --routes explicit,hybrid
#        BEDS=cylinder benchmarks/run_routes.sh            # the quick bed only
#
# Prints the tables (wall time to max force ratio 1e-2 ... 1e-12 per route, first crossing and
# sustained; final z_c, q, contacts; pairwise contact-network overlap) and writes OUT_DIR/routes.csv,
# routes_pairs.csv, routes_traces.csv.
# Environment: BEDS (any of "cylinder poured poured7k pg", default "cylinder poured poured7k"), BUILD_DIR (default <source>/build-bench),
# JOBS (default 2), OUT_DIR (default <source>/out/bench_routes), SKIP_BUILD=1 (use the binary as it is).
# Defaults: 300 s wall budget per route, 1 thread, target 1e-12, both friction cases (later options
# given on the command line override them). Timings on a shared machine are indicative: the program
# prints the load average at the start and end (and the CSV at the start of every route).
set -eu
SRC=$(cd "$(dirname "$0")/.." && pwd)
BUILD_DIR=${BUILD_DIR:-$SRC/build-bench}
JOBS=${JOBS:-2}
OUT_DIR=${OUT_DIR:-$SRC/out/bench_routes}
BEDS=${BEDS:-cylinder poured poured7k}
if [ "${SKIP_BUILD:-0}" != 1 ]; then
  if [ ! -f "$BUILD_DIR/build.ninja" ]; then
    cmake -S "$SRC" -B "$BUILD_DIR" -G Ninja -DCMAKE_BUILD_TYPE=Release
  fi
  cmake --build "$BUILD_DIR" --target bench_routes -j "$JOBS"
fi
mkdir -p "$OUT_DIR"
echo "machine: $(nproc) cores; uptime: $(uptime)"
if command -v git >/dev/null 2>&1 && git -C "$SRC" rev-parse --short HEAD >/dev/null 2>&1; then
  echo "source: commit $(git -C "$SRC" rev-parse --short HEAD); uncommitted changes in src/ solvers/:" \
    "$(git -C "$SRC" status --porcelain -- src solvers | wc -l) file(s)"
fi
set -- --budget-seconds 300 --threads 1 --friction-cases material,0 \
  --csv "$OUT_DIR/routes.csv" --traces "$OUT_DIR/routes_traces.csv" "$@"
for bed in $BEDS; do
  case $bed in
    cylinder)
      set -- "$@" --bed "$SRC/data/voropp_cylinder_tomo.csv" --length-unit d --diameter 1 --name voropp_cylinder_tomo ;;
    poured)
      set -- "$@" --bed "$SRC/data/poured_cylinder_10k_tomo.csv" --length-unit d --diameter 1 --name poured_10k ;;
    poured7k)
      set -- "$@" --bed "$SRC/data/poured_cylinder_10k_tomo.csv" --length-unit d --diameter 1 --shell 1.4 \
        --name poured_10k_shell1.4 ;;
    pg)
      # The centres' bounding box shrunk by 4 d on every side (file units = d), as bench_explicit selects.
      PG_BOX=$(awk '!/^#/ && NF >= 3 {
          for (k = 1; k <= 3; k++) { if (n == 0 || $k < lo[k]) lo[k] = $k; if (n == 0 || $k > hi[k]) hi[k] = $k }
          n++ }
        END { printf "%.17g %.17g %.17g %.17g %.17g %.17g", lo[1] + 4, lo[2] + 4, lo[3] + 4, hi[1] - 4, hi[2] - 4, hi[3] - 4 }' \
        "$SRC/data/pg_10000_periodic.txt")
      # shellcheck disable=SC2086 # six numbers
      set -- "$@" --bed "$SRC/data/pg_10000_periodic.txt" --length-unit d --diameter 1 --container box \
        --region box --box $PG_BOX --name pg_10000_box ;;
    *) echo "run_routes.sh: unknown bed '$bed' (cylinder, poured, poured7k, pg)" >&2; exit 2 ;;
  esac
done
"$BUILD_DIR/benchmarks/bench_routes" "$@"
echo "uptime at end: $(uptime)"
