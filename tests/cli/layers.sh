#!/usr/bin/env bash
# The layering of lib/ (cmake/layers.cmake) holds on the tree, and the check fails, naming the
# file and the layers it may use, when a header includes a layer it must not.
source "$(dirname "$0")/lib.sh" "$@"

out=$(cmake -DROOT="$SRC" -P "$SRC/cmake/check_layers.cmake" 2>&1)
if [ $? -eq 0 ] && grep -q 'include only the layers they may use' <<<"$out"; then pass; else fail "the tree: $out"; fi

# A copy of lib/ with deliberate wrong includes: the controller including the simulator, and
# the scan layer including the bench that sits above it.
mkdir -p "$WORK/tree/cmake"
cp -r "$SRC/lib" "$WORK/tree/lib"
cp "$SRC/cmake/layers.cmake" "$SRC/cmake/check_layers.cmake" "$WORK/tree/cmake/"
sed -i '0,/#include "robot\/serial_chain.h"/s//#include "robot\/serial_chain.h"\n#include "sim\/phantom.h"/' \
  "$WORK/tree/lib/control/robot_model.h"
grep -q '"sim/phantom.h"' "$WORK/tree/lib/control/robot_model.h" || fail "the test did not plant its wrong include"
echo '#include "bench/simulated_bench.h"' >> "$WORK/tree/lib/scan/scan_runner.cpp"
out=$(cmake -DROOT="$WORK/tree" -P "$WORK/tree/cmake/check_layers.cmake" 2>&1)
rc=$?
if [ $rc -ne 0 ]; then pass; else fail "wrong includes passed the check"; fi
grep -q 'lib/control/robot_model.h: #include "sim/phantom.h"  (layer control may use: core force robot)' <<<"$out" && pass \
  || fail "the message does not name the controller's wrong include: $out"
grep -q 'lib/scan/scan_runner.cpp: #include "bench/simulated_bench.h"' <<<"$out" && pass \
  || fail "the message does not name the scan layer's wrong include: $out"
# A folder of lib/ that is no layer is refused too (a new folder must take its place in the table).
mkdir -p "$WORK/tree/lib/gadget" && touch "$WORK/tree/lib/gadget/x.h"
out=$(cmake -DROOT="$WORK/tree" -P "$WORK/tree/cmake/check_layers.cmake" 2>&1)
grep -q 'lib/gadget/ is not a layer' <<<"$out" && pass || fail "an unknown folder passed: $out"
finish
