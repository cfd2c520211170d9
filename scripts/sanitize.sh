#!/usr/bin/env bash
# The test suite under the sanitizers (docs/testing.md): configures and builds robus with
# ROBUS_SANITIZE in a build directory of its own, runs ctest there with the test Redis
# (scripts/with-test-redis.sh), and fails when any sanitizer reported anything - also in a tool
# run by a CLI test that expected the tool to fail (every report goes to a log file of its own,
# collected and printed at the end, so a report is never lost in an exit code a test accepted).
#
#   scripts/sanitize.sh [asan|tsan] [--unit] [--no-build] [CTEST_ARGS...]
#     asan        ASan + UBSan (+ LeakSanitizer), build-asan/ (default)
#     tsan        ThreadSanitizer, build-tsan/; with no ctest arguments it runs the tests of
#                 robus's threads (recorder, journal, loopback peers, live server, compounding,
#                 parallel_for, dHash/Hamming index, stereo)
#     --unit      only the GoogleTest suites (robus_tests, robus_pcd_pcl_tests and
#                 robus_fuzz_regression_tests), no CLI tests: what .ci/run runs
#     --no-build  run the suite of an existing build directory
#   SANITIZE_JOBS (default 2) is the -j of the build and of ctest.
#   Exit: 0 clean, 1 a test failed or a sanitizer reported, 2 bad usage.
set -uo pipefail
cd "$(dirname "$0")/.."
ROOT=$PWD
kind=asan
unit=0
build=1
ctest_args=()
for arg in "$@"; do
  case "$arg" in
    asan | tsan) kind=$arg ;;
    --unit) unit=1 ;;
    --no-build) build=0 ;;
    -h | --help) sed -n '2,17p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
    *) ctest_args+=("$arg") ;;
  esac
done
jobs=${SANITIZE_JOBS:-2}
SUPP=$ROOT/scripts/sanitizers
if [ "$kind" = asan ]; then
  dir=build-asan
  sanitizers=address,undefined
  targets=(all)
  [ $unit = 1 ] && targets=(robus_tests robus_pcd_pcl_tests robus_fuzz_regression_tests)
else
  dir=build-tsan
  sanitizers=thread
  targets=(robus_tests)
  if [ ${#ctest_args[@]} = 0 ]; then
    ctest_args=(-R '^(Record|SpscRing|VolumeCompounding|VolumeHoleFilling|VolumePlusModes|CoreParallel|ImageDhash|ImageHammingIndex|StereoCamera)')
  fi
fi
if [ $unit = 1 ]; then
  ctest_args+=(-E '^cli\.')
fi

if [ $build = 1 ]; then
  # PRE_TEST: the test lists are read when ctest runs, with the options and suppressions below
  # exported, not right after the link (where an uninstrumented library's report at start-up,
  # e.g. libOpenNI2's under TSan, would fail the build).
  cmake -S . -B "$dir" -DROBUS_BUILD_TESTS=ON -DROBUS_BUILD_BENCH=OFF -DROBUS_SANITIZE=$sanitizers \
    -DCMAKE_GTEST_DISCOVER_TESTS_DISCOVERY_MODE=PRE_TEST -DROBUS_TEST_SUITES="${ROBUS_TEST_SUITES:-}" \
    ${CMAKE_CXX_COMPILER_LAUNCHER:+-DCMAKE_CXX_COMPILER_LAUNCHER=$CMAKE_CXX_COMPILER_LAUNCHER} >/dev/null || exit 1
  known=$(cmake --build "$dir" --target help)
  for t in "${targets[@]}"; do
    # A partial suite (ROBUS_TEST_SUITES, docs/testing.md) may leave out robus_pcd_pcl_tests.
    [ "$t" = all ] || grep -q "\.\.\. $t\$" <<<"$known" || continue
    cmake --build "$dir" -j"$jobs" --target "$t" || exit 1
  done
fi

logs=$(mktemp -d)
trap 'rm -rf "$logs"' EXIT
# halt_on_error: the first report ends the program (its test fails); log_path: every report also
# lands in $logs, whatever the test made of the exit code. Suppressions are for third-party
# code only (scripts/sanitizers/*.supp say why for each line).
export ASAN_OPTIONS="halt_on_error=1:detect_leaks=1:check_initialization_order=1:strict_init_order=1:log_path=$logs/asan"
# GCC 12's UBSan runtime does not honour log_path (checked: its reports go to stderr whatever
# UBSAN_OPTIONS or ASAN_OPTIONS say); its "runtime error:" lines are looked for in ctest's log.
export UBSAN_OPTIONS="halt_on_error=1:print_stacktrace=1:suppressions=$SUPP/ubsan.supp"
export LSAN_OPTIONS="suppressions=$SUPP/lsan.supp:print_suppressions=0"
export TSAN_OPTIONS="halt_on_error=1:second_deadlock_stack=1:suppressions=$SUPP/tsan.supp:log_path=$logs/tsan"

start=$(date +%s)
scripts/with-test-redis.sh ctest --test-dir "$dir" --output-on-failure -j"$jobs" "${ctest_args[@]}"
rc=$?
echo "sanitize: ctest ($kind) finished with $rc in $(($(date +%s) - start)) s" >&2
ubsan=$(grep -h -B2 -A12 ': runtime error: ' "$dir"/Testing/Temporary/LastTest*.log 2>/dev/null)
if [ -n "$ubsan" ]; then
  echo "sanitize: UndefinedBehaviorSanitizer reports in the tests' output:" >&2
  echo "$ubsan" >&2
  rc=1
fi
reports=$(ls "$logs" 2>/dev/null)
if [ -n "$reports" ]; then
  echo "sanitize: $(echo "$reports" | wc -l) sanitizer report(s):" >&2
  for f in "$logs"/*; do
    echo "==== $(basename "$f")" >&2
    cat "$f" >&2
  done
  rc=1
fi
[ $rc = 0 ] && echo "sanitize: $kind clean" >&2
exit $(( rc == 0 ? 0 : 1 ))
