# trim-scan on a phantom-sim freehand exam (time-scale 0.2, about 72 s): reductions, coverage of
# every annotated organ, a valid replayable session; bad input.
source "$(dirname "$0")/lib.sh"
T="$BIN/trim-scan"
PY=/usr/bin/python3
"$BIN/phantom-sim" freehand --time-scale 0.2 --image-width 128 --image-height 128 -o "$WORK/f.h5" -q && pass || fail "exam"
# The exam runs 5x fast: scale the time constants of trim-scan with it.
SCALED="--section 0.2 --revisit-gap 0.6 --fill-gap 0.6 --lift-time 0.2 --travel-speed 0.25 --turn-rate 2.5"
"$T" "$WORK/f.h5" -o "$WORK/t.h5" --report "$WORK/r.json" -q $SCALED && pass || fail "trim run"
$PY - "$WORK/f.h5" "$WORK/t.h5" "$WORK/r.json" <<'PY' && pass || fail "trim figures"
import h5py, json, sys, numpy as np
f, t, r = h5py.File(sys.argv[1]), h5py.File(sys.argv[2]), json.load(open(sys.argv[3]))
assert abs(r["full_time_s"] - f["streams/wrench/t"][-1]) < 0.01
assert r["time_reduction_pct"] > 35, r["time_reduction_pct"]
# Distance on the skin (bridges are in the air; the exam runs 5x fast, so its bridges weigh more).
on_skin = 100 * (1 - r["trimmed_contact_distance_m"] / r["full_contact_distance_m"])
assert on_skin > 40, on_skin
assert r["trimmed_distance_m"] < r["full_distance_m"] and r["scan_distance_smoothed_m"] < 0.5 * r["full_distance_smoothed_m"], r
kinds = {s["kind"] for s in r["removed"]}
assert "transition" in kinds and "redundant" in kinds, kinds
# The gallbladder re-check at the end is removed as redundant.
last_gb = [s for s in r["removed"] if s["organ"] == "gallbladder" and s["t_start_s"] > 0.9 * r["full_time_s"] - 10]
assert last_gb and last_gb[0]["kind"] == "redundant", r["removed"]
# Every annotated organ is still covered by the trimmed scan.
for c in r["coverage"]:
    assert c["covered_fraction"] >= 0.95, c
kept_organs = {s["organ"] for s in r["kept"]}
assert kept_organs == {"liver", "gallbladder", "pancreas", "aorta", "right_kidney", "left_kidney"}, kept_organs
# The trimmed session: every stream time-continuous and increasing, same length as the report.
for k in ("probe_pose", "wrench"):
    tt = t["streams/%s/t" % k][:]
    d = np.diff(tt)
    assert np.all(d > 0) and d.max() < 0.1, (k, d.min(), d.max())
    assert abs(tt[-1] - r["trimmed_time_s"]) < 0.02
assert len(t["streams/ultrasound/t"]) > 0
segs = json.loads(t["metadata/trim"][()])["segments"]
bridges = [s for s in segs if s["kind"] == "bridge"]
assert len(bridges) == len(r["bridges"]) >= 5, len(bridges)
planes = [p.decode() if isinstance(p, bytes) else p for p in t["annotations/plane"][:]]
assert planes.count("bridge") == len(bridges)
# No image frames inside a bridge; force back to zero in the air.
ut = t["streams/ultrasound/t"][:]
wt, wf = t["streams/wrench/t"][:], t["streams/wrench/force"][:]
for b in bridges:
    mid = (ut > b["t_start_s"] + 0.05) & (ut < b["t_end_s"] - 0.05)
    assert not mid.any(), b
    air = (wt > b["t_start_s"] + 0.2) & (wt < b["t_end_s"] - 0.2)
    assert np.abs(wf[air]).max() < 1e-9, b
PY
"$BIN/pod-extract" "$WORK/t.h5" -o "$WORK/pod.csv" -q && pass || fail "trimmed session readable by pod-extract"

# External annotations replace the session's: only the aorta.
$PY - "$WORK/f.h5" "$WORK/a.json" <<'PY'
import h5py, json, sys
f = h5py.File(sys.argv[1])
org = [o.decode() if isinstance(o, bytes) else o for o in f["annotations/organ"][:]]
i = org.index("aorta")
json.dump({"annotations": [{"t_start": float(f["annotations/t_start"][i]), "t_end": float(f["annotations/t_end"][i]),
                            "organ": "aorta", "plane": "transverse", "text": "aorta only"}]}, open(sys.argv[2], "w"))
PY
"$T" "$WORK/f.h5" -o "$WORK/ta.h5" --annotations "$WORK/a.json" --report "$WORK/ra.json" -q $SCALED && pass || fail "--annotations"
$PY -c "
import json; r=json.load(open('$WORK/ra.json'))
assert {s['organ'] for s in r['kept']} == {'aorta'} and r['time_reduction_pct'] > 80, r['kept']" && pass || fail "--annotations figures"

# Bad input: exit 2, message names the file, no output.
"$BIN/phantom-sim" freehand --time-scale 0.05 --no-images -o "$WORK/noann.h5" -q
$PY -c "
import h5py; f=h5py.File('$WORK/noann.h5','a'); del f['annotations']"
expect_exit 2 "$WORK/o1.h5" "noann.h5: no annotated areas of interest" -- "$T" "$WORK/noann.h5" -o "$WORK/o1.h5"
printf '{"annotations": [{"t_start": "x"}]}' > "$WORK/bad.json"
expect_exit 2 "$WORK/o2.h5" "bad.json: does not match schema" -- "$T" "$WORK/f.h5" -o "$WORK/o2.h5" --annotations "$WORK/bad.json"
printf 'not hdf5' > "$WORK/text.h5"
expect_exit 2 "$WORK/o3.h5" "text.h5: not an HDF5 file" -- "$T" "$WORK/text.h5" -o "$WORK/o3.h5"
expect_exit 2 "" "output exists" -- "$T" "$WORK/f.h5" -o "$WORK/t.h5"
expect_exit 2 "$WORK/o4.csv" "output must end in .h5" -- "$T" "$WORK/f.h5" -o "$WORK/o4.csv"
finish
