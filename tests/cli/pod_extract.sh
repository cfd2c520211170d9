# pod-extract end to end on the examples, and its refusals of bad input.
source "$(dirname "$0")/lib.sh"
P="$BIN/pod-extract"
EX="$SRC/examples"

"$P" "$EX/expert_forces.csv" -o "$WORK/pod.csv" --summary "$WORK/s.json" -q && pass || fail "csv run"
head -1 "$WORK/pod.csv" | grep -qx "t,nx,ny,nz,sigma1,sigma2,sigma3" && pass || fail "csv header"
[ "$(wc -l < "$WORK/pod.csv")" = 10001 ] && pass || fail "csv rows"
/usr/bin/python3 - "$WORK/s.json" <<'PY' && pass || fail "summary figures"
import json, sys
s = json.load(open(sys.argv[1]))
assert s["samples"] == 10000 and s["window"] == 100, s
sig = s["sigma_mean_N"]
# The generator (scripts/make-examples.py): magnitude 12.5 N rms ~12.7, noise 0.12/0.08/0.05 N.
assert 12.0 < sig[0] < 13.5 and 0.05 < sig[1] < 0.2 and 0.03 < sig[2] < 0.15, sig
assert s["provenance"]["tool"] == "pod-extract" and "expert_forces.csv" in s["provenance"]["command_line"]
PY
"$P" "$EX/session_small.h5" -o "$WORK/pod.h5" -q && pass || fail "session run"
h5dump -A "$WORK/pod.h5" | grep -q '"robus-pod"' && pass || fail "h5 format attribute"
# Same numbers from the session and from the CSV (same forces, CSV rounded to 0.1 mN).
"$P" "$EX/session_small.h5" -o - -q --window 100 | tail -1 > "$WORK/a"
tail -1 "$WORK/pod.csv" > "$WORK/b"
/usr/bin/python3 -c "
a=[float(x) for x in open('$WORK/a').read().split(',')]; b=[float(x) for x in open('$WORK/b').read().split(',')]
assert all(abs(x-y) < 1e-3 for x,y in zip(a,b)), (a,b)" && pass || fail "session vs csv"
# Overwrite protection.
expect_exit 2 "" "output exists" -- "$P" "$EX/expert_forces.csv" -o "$WORK/pod.csv"
"$P" "$EX/expert_forces.csv" -o "$WORK/pod.csv" --force -q && pass || fail "--force"

# Malformed input: exit 2, message names the file, no output left behind.
printf '' > "$WORK/empty.csv"
printf 't,fx,fy,fz\n0,1,2,3\n1,2,3\n' > "$WORK/ragged.csv"
printf 't,fx,fy\n0,1,2\n' > "$WORK/cols.csv"
printf 'hello, I am not a session\n' > "$WORK/text.h5"
head -c 4000 "$EX/session_small.h5" > "$WORK/truncated.h5"
/usr/bin/python3 - "$EX/session_small.h5" "$WORK/v2.h5" "$WORK/nowrench.h5" "$WORK/badjson.h5" "$WORK/nan.h5" <<'PY'
import h5py, shutil, sys, numpy as np
for p in sys.argv[2:]: shutil.copy(sys.argv[1], p)
with h5py.File(sys.argv[2], "a") as h: h.attrs["format_version"] = "2.0"
with h5py.File(sys.argv[3], "a") as h: del h["streams/wrench"]
with h5py.File(sys.argv[4], "a") as h:
    del h["metadata/calibration"]
    h["metadata"].create_dataset("calibration", data='{"image_to_probe": [1, 2,', dtype=h5py.string_dtype())
with h5py.File(sys.argv[5], "a") as h: h["streams/wrench/force"][5, 1] = np.nan
PY
expect_exit 2 "$WORK/o1.csv" "empty.csv: empty CSV" -- "$P" "$WORK/empty.csv" -o "$WORK/o1.csv"
expect_exit 2 "$WORK/o2.csv" "ragged.csv: line 3: 3 fields" -- "$P" "$WORK/ragged.csv" -o "$WORK/o2.csv"
expect_exit 2 "$WORK/o3.csv" "cols.csv: header has no column 'fz'" -- "$P" "$WORK/cols.csv" -o "$WORK/o3.csv"
expect_exit 2 "$WORK/o4.csv" "text.h5: not an HDF5 file" -- "$P" "$WORK/text.h5" -o "$WORK/o4.csv"
expect_exit 2 "$WORK/o5.h5" "truncated.h5:" -- "$P" "$WORK/truncated.h5" -o "$WORK/o5.h5"
expect_exit 2 "$WORK/o6.h5" "v2.h5: session format version 2.0 is not supported" -- "$P" "$WORK/v2.h5" -o "$WORK/o6.h5"
expect_exit 2 "$WORK/o7.h5" "nowrench.h5: /streams/wrench: missing" -- "$P" "$WORK/nowrench.h5" -o "$WORK/o7.h5"
expect_exit 2 "$WORK/o11.csv" "badjson.h5: /metadata/calibration: not valid JSON" -- "$P" "$WORK/badjson.h5" -o "$WORK/o11.csv"
expect_exit 2 "$WORK/o12.csv" "nan.h5: /streams/wrench/force: sample 5 is not finite" -- "$P" "$WORK/nan.h5" -o "$WORK/o12.csv"
expect_exit 2 "$WORK/o8.csv" "absent.csv: cannot open" -- "$P" "$WORK/absent.csv" -o "$WORK/o8.csv"
expect_exit 2 "$WORK/o9.csv" "--window" -- "$P" "$EX/expert_forces.csv" -o "$WORK/o9.csv" --window 0
expect_exit 2 "$WORK/o10.txt" "output must end in" -- "$P" "$EX/expert_forces.csv" -o "$WORK/o10.txt"
finish
