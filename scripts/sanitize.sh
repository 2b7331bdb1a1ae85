#!/usr/bin/env bash
# The sanitizer test configuration: configures and builds packrelax with
# -DPACKRELAX_SANITIZE=address,undefined in its own folder (build-sanitize/), runs the ctest suite
# under it (without the `long` label unless --with-long), then the CLI on the small shipped sample
# (relax on each --mode, info, analyze of a run directory, bad inputs that must exit 2), and prints a
# summary: tests passed/failed, CLI runs, sanitizer reports, suppressions used. Exits 0 only when
# every test and CLI run passed and no sanitizer reported anything.
#
# Usage: scripts/sanitize.sh [--sanitizers LIST] [--build-dir DIR] [--jobs N] [--no-build]
#                            [--targets "T1 T2"] [--with-long] [--ctest-regex RE]
# --targets builds only those ninja targets (e.g. "packrelax test_app"); pair it with a
# --ctest-regex that selects only their tests (ctest reports the tests of unbuilt binaries as failed).
#
# The Python module is not built here: an instrumented extension cannot be loaded by the
# uninstrumented Debian interpreter without preloading the sanitizer runtime; tests/python runs
# the same library code through the module in the normal build. Test timeouts are 4x the normal
# ones (PACKRELAX_TEST_TIMEOUT_SCALE).
#
# Sanitizer reports go to DIR/sanitize-logs/<sanitizer>.<pid> (not to the programs' stderr, which
# the tests read); the suppression files in scripts/sanitize/ hold the known reports of the
# uninstrumented third-party libraries, each entry with a comment saying what it is.
set -uo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
SANITIZERS="address,undefined"
BUILD="$ROOT/build-sanitize"
JOBS=2
DO_BUILD=1
LABEL_EXCLUDE="long"
CTEST_REGEX=""
TARGETS=""

die() { echo "sanitize.sh: $*" >&2; exit 2; }
while [[ $# -gt 0 ]]; do
  case "$1" in
    --sanitizers) [[ $# -ge 2 ]] || die "--sanitizers needs a value"; SANITIZERS="$2"; shift 2 ;;
    --build-dir) [[ $# -ge 2 ]] || die "--build-dir needs a value"; BUILD="$(realpath -m "$2")"; shift 2 ;;
    --jobs) [[ $# -ge 2 && "$2" =~ ^[1-9][0-9]*$ ]] || die "--jobs needs a positive integer"; JOBS="$2"; shift 2 ;;
    --no-build) DO_BUILD=0; shift ;;
    --with-long) LABEL_EXCLUDE=""; shift ;;
    --ctest-regex) [[ $# -ge 2 ]] || die "--ctest-regex needs a value"; CTEST_REGEX="$2"; shift 2 ;;
    --targets) [[ $# -ge 2 ]] || die "--targets needs a value"; TARGETS="$2"; shift 2 ;;
    -h|--help) sed -n '2,21p' "${BASH_SOURCE[0]}" | sed 's/^# \{0,1\}//'; exit 0 ;;
    *) die "unknown argument '$1' (--help)" ;;
  esac
done

SUPP="$ROOT/scripts/sanitize"
LOGS="$BUILD/sanitize-logs"
WORK="$BUILD/sanitize-cli"
CLI="$BUILD/src/app/packrelax"
SAMPLE="$ROOT/data/voropp_cylinder_tomo.csv"

# The runtime options, exported before the build too: gtest_discover_tests runs every test binary
# at build time, and a leak report there would fail the build.
#   halt_on_error / exitcode: the first report ends the process with a non-zero exit.
#   detect_leaks: LeakSanitizer at exit (the third-party leaks are in lsan.supp).
#   print_suppressions: the log lists the suppressions that matched (counted in the summary).
#   detect_stack_use_after_return=0: off, as libgomp's uninstrumented threads switch stacks.
export ASAN_OPTIONS="halt_on_error=1:exitcode=86:detect_leaks=1:detect_stack_use_after_return=0:strict_string_checks=0:suppressions=$SUPP/asan.supp:log_path=$LOGS/asan:print_suppressions=1"
export LSAN_OPTIONS="suppressions=$SUPP/lsan.supp:print_suppressions=1:exitcode=87:log_path=$LOGS/lsan"
export UBSAN_OPTIONS="halt_on_error=1:print_stacktrace=1:suppressions=$SUPP/ubsan.supp:log_path=$LOGS/ubsan:print_suppressions=1"
# Two threads keep the OpenMP loops parallel (the races a sanitizer can see need threads) without
# oversubscribing a shared machine.
export OMP_NUM_THREADS="${OMP_NUM_THREADS:-2}"
# Passive waiting: with ctest -jN, N processes of two OpenMP threads share the cores, and libgomp's
# default spin-wait at every barrier then takes the cores from the threads that work.
export OMP_WAIT_POLICY="${OMP_WAIT_POLICY:-passive}"
export OPENBLAS_NUM_THREADS=1

rm -rf "$LOGS" "$WORK"
mkdir -p "$BUILD" "$LOGS" "$WORK"

# --- configure + build --------------------------------------------------------------------------
if [[ $DO_BUILD -eq 1 ]]; then
  launcher=()
  if command -v ccache >/dev/null; then launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache); fi
  cmake -S "$ROOT" -B "$BUILD" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DPACKRELAX_SANITIZE="$SANITIZERS" \
    -DPACKRELAX_BUILD_BENCHMARKS=OFF -DPACKRELAX_PYTHON=OFF "${launcher[@]}" >"$BUILD/sanitize-configure.log" 2>&1 ||
    { tail -30 "$BUILD/sanitize-configure.log"; die "configure failed (log: $BUILD/sanitize-configure.log)"; }
  echo "sanitize.sh: building $BUILD (-fsanitize=$SANITIZERS, -j$JOBS${TARGETS:+, targets $TARGETS})"
  # shellcheck disable=SC2086 # TARGETS is a list of words
  ninja -C "$BUILD" -j"$JOBS" $TARGETS >"$BUILD/sanitize-build.log" 2>&1 ||
    { tail -40 "$BUILD/sanitize-build.log"; die "build failed (log: $BUILD/sanitize-build.log)"; }
fi
[[ -x "$CLI" ]] || die "no packrelax binary at $CLI (build first, without --no-build)"
grep -q "PACKRELAX_SANITIZE:STRING=$SANITIZERS" "$BUILD/CMakeCache.txt" ||
  die "$BUILD is not a -DPACKRELAX_SANITIZE=$SANITIZERS build"

# --- the test suite -----------------------------------------------------------------------------
ctest_args=(--test-dir "$BUILD" --output-on-failure -j"$JOBS")
[[ -n "$LABEL_EXCLUDE" ]] && ctest_args+=(-LE "$LABEL_EXCLUDE")
[[ -n "$CTEST_REGEX" ]] && ctest_args+=(-R "$CTEST_REGEX")
echo "sanitize.sh: ctest ${ctest_args[*]}"
ctest "${ctest_args[@]}" >"$BUILD/sanitize-ctest.log" 2>&1
ctest_rc=$?
ctest_line="$(grep -E 'tests passed, [0-9]+ tests? failed out of [0-9]+' "$BUILD/sanitize-ctest.log" | tail -1)"
[[ -n "$ctest_line" ]] || ctest_line="ctest did not report a result (exit $ctest_rc; log $BUILD/sanitize-ctest.log)"
failed_tests="$(sed -n '/The following tests FAILED:/,$p' "$BUILD/sanitize-ctest.log" | grep -E '^\s+[0-9]+ - ' || true)"

# --- the CLI on the shipped sample --------------------------------------------------------------
cli_total=0
cli_failed=0
cli_failures=""
# run_cli NAME "EXPECTED EXIT CODES" ARGS...: runs the sanitized CLI, logs to WORK/NAME.log.
run_cli() {
  local name="$1" expected="$2"
  shift 2
  cli_total=$((cli_total + 1))
  "$CLI" "$@" >"$WORK/$name.log" 2>&1
  local rc=$?
  if [[ " $expected " == *" $rc "* ]]; then
    printf '  %-28s exit %-3s ok\n' "$name" "$rc"
  else
    printf '  %-28s exit %-3s FAILED (expected %s; log %s)\n' "$name" "$rc" "$expected" "$WORK/$name.log"
    cli_failed=$((cli_failed + 1))
    cli_failures+="  $name: exit $rc, expected $expected"$'\n'
  fi
}

echo "sanitize.sh: CLI runs on $(basename "$SAMPLE") (logs in $WORK)"
common=(--length-unit d --diameter 1)
run_cli info 0 info "$SAMPLE" "${common[@]}"
run_cli info_json 0 info "$SAMPLE" "${common[@]}" --json
# The explicit route is capped (it needs minutes to equilibrium here): 0 or 3 (not converged) both
# mean the run ended as designed. Checkpoints every 2 000 steps exercise the checkpoint writer,
# and the resume continues from the last one.
run_cli relax_explicit "0 3" relax "$SAMPLE" "${common[@]}" --mode explicit --max-steps 6000 --checkpoint-every 2000 \
  --progress-every 1 -o "$WORK/explicit"
run_cli relax_explicit_resume "0 3" relax "$SAMPLE" "${common[@]}" --mode explicit --max-steps 8000 \
  --resume "$WORK/explicit" -o "$WORK/explicit"
run_cli relax_implicit "0 3" relax "$SAMPLE" "${common[@]}" --mode implicit --progress-every 1 -o "$WORK/implicit"
run_cli relax_hybrid "0 3" relax "$SAMPLE" "${common[@]}" --mode hybrid --progress-every 1 -o "$WORK/hybrid"
for route in explicit implicit hybrid; do
  run_cli "analyze_$route" 0 analyze "$WORK/$route" -o "$WORK/analysis_$route"
done
run_cli analyze_input 0 analyze "$SAMPLE" "${common[@]}" -o "$WORK/analysis_input"
# Bad inputs (the kinds tests/io and tests/app check): exit 2 with a message, never a crash.
printf 'id,x,y,z\n1,0,0,0\n2,1,0,nonsense\n' >"$WORK/bad_token.csv"
printf 'id,x,y,z,r\n' >"$WORK/header_only.csv"
: >"$WORK/empty.csv"
printf 'x\n' >"$WORK/a_file"
run_cli bad_missing_file 2 info /nonexistent/packing.csv
run_cli bad_token 2 info "$WORK/bad_token.csv" "${common[@]}"
run_cli bad_header_only 2 info "$WORK/header_only.csv" "${common[@]}"
run_cli bad_empty_file 2 info "$WORK/empty.csv" "${common[@]}"
run_cli bad_length_unit 2 info "$SAMPLE" --length-unit furlong
run_cli bad_no_contact 2 relax "$SAMPLE" --length-unit d --diameter 0.5 --mode explicit -o "$WORK/bad_no_contact"
run_cli bad_dt 2 relax "$SAMPLE" "${common[@]}" --mode explicit --dt 1.0 -o "$WORK/bad_dt"
run_cli bad_nan_option 2 relax "$SAMPLE" "${common[@]}" --max-force-ratio nan -o "$WORK/bad_nan"
run_cli bad_out_is_file 2 relax "$SAMPLE" "${common[@]}" --max-steps 10 -o "$WORK/a_file"
run_cli bad_resume_missing 2 relax "$SAMPLE" "${common[@]}" --mode explicit --resume /nonexistent/run -o "$WORK/bad_resume"
run_cli bad_analyze_empty_dir 2 analyze "$WORK/bad_dt" -o "$WORK/bad_analyze"
run_cli bad_subcommand 2 frobnicate

# --- sanitizer reports and suppressions ---------------------------------------------------------
report_files=()
while IFS= read -r f; do report_files+=("$f"); done < <(
  grep -lE 'ERROR: (Address|Leak|Thread|Memory)Sanitizer|runtime error:|SUMMARY: (Address|Leak|Undefined)' "$LOGS"/* 2>/dev/null || true)
# "Suppressions used:", a header line ("count bytes template"), one line per pattern, a dashed line.
suppressed="$(cat "$LOGS"/* 2>/dev/null |
  awk '/Suppressions used:/ {on = 1; next} on && /^-+$/ {on = 0} on && /^ *[0-9]/ {print $NF}' |
  sort | uniq -c | sort -rn || true)"

echo
echo "=== sanitize.sh summary (-fsanitize=$SANITIZERS, $BUILD) ==="
[[ -n "$TARGETS" || -n "$CTEST_REGEX" ]] && echo "part of the suite: targets '${TARGETS:-all}', ctest -R '${CTEST_REGEX:-.}'"
echo "tests: $ctest_line${LABEL_EXCLUDE:+ (label '$LABEL_EXCLUDE' excluded)}"
[[ -n "$failed_tests" ]] && echo "$failed_tests"
echo "CLI runs: $((cli_total - cli_failed)) of $cli_total as expected"
[[ -n "$cli_failures" ]] && printf '%s' "$cli_failures"
echo "sanitizer reports: ${#report_files[@]}"
for f in "${report_files[@]}"; do
  echo "  $f: $(grep -m1 -E 'ERROR: [A-Za-z]+Sanitizer|runtime error:' "$f")"
done
if [[ -n "$suppressed" ]]; then
  echo "suppressions used (processes matching, pattern):"
  echo "$suppressed" | sed 's/^/  /'
else
  echo "suppressions used: none"
fi
if [[ $ctest_rc -eq 0 && $cli_failed -eq 0 && ${#report_files[@]} -eq 0 ]]; then
  echo "result: PASS"
  exit 0
fi
echo "result: FAIL"
exit 1
