#!/usr/bin/env bash
# Long fuzzing runs of the libFuzzer harnesses (fuzz/, docs/fuzzing.md).
#
#   scripts/fuzz.sh HARNESS|all SECONDS [BUILD_DIR]
#
# BUILD_DIR (default build-fuzz) is a clang build configured with -DROBUS_BUILD_FUZZERS=ON. Each
# harness runs SECONDS on its corpus (BUILD_DIR/fuzz-corpus/HARNESS, grown by the run) and seeds
# (BUILD_DIR/fuzz-seeds/HARNESS); crashing inputs land in BUILD_DIR/fuzz-artifacts/, the full
# libFuzzer log in BUILD_DIR/fuzz-logs/HARNESS.log. One line per harness on stdout: executions,
# corpus size, coverage (libFuzzer's cov: edges and ft: features), crashes. Exit 0 when no
# harness crashed, 1 when one did, 2 on bad usage.
set -euo pipefail

usage() { echo "usage: scripts/fuzz.sh HARNESS|all SECONDS [BUILD_DIR]" >&2; exit 2; }
case "${1:-}" in -h|--help) echo "usage: scripts/fuzz.sh HARNESS|all SECONDS [BUILD_DIR]"; exit 0 ;; esac
[ $# -ge 2 ] && [ $# -le 3 ] || usage
which=$1
seconds=$2
[[ $seconds =~ ^[0-9]+$ ]] && [ "$seconds" -gt 0 ] || { echo "fuzz.sh: SECONDS must be a positive integer" >&2; exit 2; }
root=$(cd "$(dirname "$0")/.." && pwd)
build=${3:-$root/build-fuzz}
[ -d "$build/fuzz" ] || { echo "fuzz.sh: $build/fuzz: no harnesses (configure with -DROBUS_BUILD_FUZZERS=ON and build)" >&2; exit 2; }

if [ "$which" = all ]; then
  harnesses=$(cd "$root/fuzz" && ls harness_*.cpp | sed 's/^harness_//; s/\.cpp$//')
else
  [ -f "$root/fuzz/harness_$which.cpp" ] || { echo "fuzz.sh: no harness '$which' (fuzz/harness_$which.cpp)" >&2; exit 2; }
  harnesses=$which
fi

mkdir -p "$build/fuzz-logs" "$build/fuzz-artifacts"
# Leaks inside third-party libraries are suppressed as in the sanitized suite
# (scripts/sanitizers/lsan.supp says why for each line).
export LSAN_OPTIONS="suppressions=$root/scripts/sanitizers/lsan.supp:print_suppressions=0"
printf "%-14s %12s %8s %8s %8s %8s\n" harness executions corpus edges features crashes
status=0
for h in $harnesses; do
  bin=$build/fuzz/fuzz_$h
  if [ ! -x "$bin" ]; then
    printf "%-14s %s\n" "$h" "not built ($bin)"
    status=1
    continue
  fi
  corpus=$build/fuzz-corpus/$h
  seeds=$build/fuzz-seeds/$h
  mkdir -p "$corpus" "$seeds"
  log=$build/fuzz-logs/$h.log
  before=$(ls "$build/fuzz-artifacts" | grep -c "^$h-" || true)
  rc=0
  # libhdf5 has no frame pointers: its leaks can be told apart (and suppressed by function) only
  # with the slow unwinder at every malloc.
  unwind=""
  [ "$h" = session_h5 ] && unwind=fast_unwind_on_malloc=0
  ASAN_OPTIONS="${ASAN_OPTIONS:+$ASAN_OPTIONS:}$unwind" "$bin" -max_total_time="$seconds" -print_final_stats=1 -rss_limit_mb=2048 -timeout=20 \
    -artifact_prefix="$build/fuzz-artifacts/$h-" "$corpus" "$seeds" >"$log" 2>&1 || rc=$?
  after=$(ls "$build/fuzz-artifacts" | grep -c "^$h-" || true)
  execs=$(awk '/stat::number_of_executed_units/ {print $2}' "$log" | tail -1)
  edges=$(grep -o 'cov: [0-9]*' "$log" | tail -1 | awk '{print $2}')
  features=$(grep -o 'ft: [0-9]*' "$log" | tail -1 | awk '{print $2}')
  printf "%-14s %12s %8s %8s %8s %8s\n" "$h" "${execs:-?}" "$(ls "$corpus" | wc -l)" "${edges:-?}" "${features:-?}" \
    "$((after - before))"
  if [ "$rc" -ne 0 ]; then
    status=1
    grep -m1 -E "ERROR: (AddressSanitizer|LeakSanitizer|libFuzzer)|runtime error|not a clean refusal|SUMMARY" "$log" | sed "s/^/  $h: /" || true
  fi
done
exit $status
