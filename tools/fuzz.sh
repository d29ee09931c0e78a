#!/usr/bin/env bash
# Builds the libFuzzer targets (tests/fuzz, clang with ASan + UBSan) and runs each in turn for a
# given time or number of runs, starting from the seed corpus and the regression inputs kept in
# tests/fuzz. Prints, per target: executions, coverage (libFuzzer's cov:), features (ft:) and the
# number of findings, whose inputs land in $BUILD/findings/<target>/ (minimise one with
#   $BUILD/tests/fuzz/fuzz_<target> -minimize_crash=1 -runs=10000 <input>
# and keep it under tests/fuzz/regressions/<target>/).
#
#   tools/fuzz.sh [-t SECONDS] [-r RUNS] [-j JOBS] [TARGET...]    (default: every target, 60 s)
#   HAPTIC_FUZZ_BUILD=dir   build folder (default build-fuzz beside this script's repository)
set -euo pipefail
here="$(cd "$(dirname "$0")/.." && pwd)"
build="${HAPTIC_FUZZ_BUILD:-$here/build-fuzz}"
seconds=60 runs=-1 jobs=2
while getopts "t:r:j:" o; do
  case $o in
    t) seconds=$OPTARG ;;
    r) runs=$OPTARG ;;
    j) jobs=$OPTARG ;;
    *) sed -n '2,12p' "$0"; exit 2 ;;
  esac
done
shift $((OPTIND - 1))
targets=("$@")
if [ ${#targets[@]} -eq 0 ]; then
  for f in "$here"/tests/fuzz/fuzz_*.cpp; do n=$(basename "$f" .cpp); targets+=("${n#fuzz_}"); done
fi

if [ ! -f "$build/CMakeCache.txt" ]; then
  CC=clang CXX=clang++ cmake -S "$here" -B "$build" -DCMAKE_BUILD_TYPE=RelWithDebInfo \
    -DHAPTIC_FUZZ=ON -DHAPTIC_BUILD_TESTS=OFF -DHAPTIC_BUILD_HOST=OFF >/dev/null
fi
cmake --build "$build" -j"$jobs" --target $(printf 'fuzz_%s ' "${targets[@]}") >/dev/null

# The zip parsers read from a per-run temporary file: keep it in memory where we can.
if [ -z "${TMPDIR:-}" ] && [ -d /dev/shm ] && [ -w /dev/shm ]; then export TMPDIR=/dev/shm; fi
# A leak report would end a run as a finding; the parsers own nothing outside RAII, so keep it.
export ASAN_OPTIONS="${ASAN_OPTIONS:-detect_leaks=1:abort_on_error=1:symbolize=1}"
export UBSAN_OPTIONS="${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}"
printf '%-18s %12s %8s %8s %8s %9s\n' target executions seconds cov ft findings
for t in "${targets[@]}"; do
  bin="$build/tests/fuzz/fuzz_$t"
  work="$build/corpus/$t" found="$build/findings/$t"
  mkdir -p "$work" "$found"
  seeds=()
  for d in "$here/tests/fuzz/corpus/$t" "$here/tests/fuzz/regressions/$t"; do
    [ -d "$d" ] && seeds+=("$d")
  done
  log="$build/fuzz_$t.log"
  stamp="$build/.fuzz_$t.start"
  touch "$stamp"
  t0=$(date +%s)
  set +e
  "$bin" "$work" "${seeds[@]}" -max_total_time="$seconds" -runs="$runs" -max_len=65536 \
    -rss_limit_mb=2048 -malloc_limit_mb=2048 -timeout=10 -print_final_stats=1 \
    -artifact_prefix="$found/" >"$log" 2>&1
  rc=$?
  set -e
  secs=$(( $(date +%s) - t0 ))
  execs=$(grep -o 'stat::number_of_executed_units: *[0-9]*' "$log" | grep -o '[0-9]*$' | tail -1)
  [ -z "$execs" ] && execs=$(grep -oE '^#[0-9]+' "$log" | tail -1 | tr -d '#')
  cov=$(grep -oE 'cov: [0-9]+' "$log" | tail -1 | grep -oE '[0-9]+')
  ft=$(grep -oE 'ft: [0-9]+' "$log" | tail -1 | grep -oE '[0-9]+')
  n=$(find "$found" -type f -newer "$stamp" | wc -l)  # this run's findings only
  printf '%-18s %12s %8s %8s %8s %9s%s\n' "$t" "${execs:-?}" "$secs" "${cov:-?}" "${ft:-?}" "$n" \
    "$([ $rc -ne 0 ] && echo "  (stopped: rc $rc, see $log)")"
done
