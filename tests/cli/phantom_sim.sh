# phantom-sim: every subcommand runs, outputs are byte-identical for the same seed (with
# SOURCE_DATE_EPOCH pinning the provenance time), and bad usage exits 2.
source "$(dirname "$0")/lib.sh"
S="$BIN/phantom-sim"
export SOURCE_DATE_EPOCH=1765584000
mkdir -p "$WORK/a" "$WORK/b" "$WORK/c"

run_in() {  # run_in DIR args... : same relative command line in each directory
  local d=$1; shift
  (cd "$d" && "$S" "$@" -q)
}

for d in a b; do
  run_in "$WORK/$d" truth -o truth.json --mesh skin.ply && pass || fail "truth in $d"
  run_in "$WORK/$d" cloud -o cloud.pcd --width 200 --height 150 --seed 3 && pass || fail "cloud in $d"
  run_in "$WORK/$d" freehand -o exam.h5 --time-scale 0.04 --image-width 64 --image-height 64 --seed 3 && pass || fail "freehand in $d"
  run_in "$WORK/$d" image --at 0.03,-0.05 -o soft.png && pass || fail "image in $d"
done
for f in truth.json skin.ply cloud.pcd exam.h5 soft.png; do
  cmp -s "$WORK/a/$f" "$WORK/b/$f" && pass || fail "$f differs between two runs with the same seed"
done
run_in "$WORK/c" cloud -o cloud.pcd --width 200 --height 150 --seed 4 && pass || fail "cloud seed 4"
cmp -s "$WORK/a/cloud.pcd" "$WORK/c/cloud.pcd" && fail "different seeds gave the same cloud" || pass
run_in "$WORK/c" freehand -o exam.h5 --time-scale 0.04 --image-width 64 --image-height 64 --seed 4 && pass || fail "freehand seed 4"
cmp -s "$WORK/a/exam.h5" "$WORK/c/exam.h5" && fail "different seeds gave the same exam" || pass

/usr/bin/python3 - "$WORK/a/truth.json" "$WORK/a/exam.h5" <<'PY' && pass || fail "truth and session figures"
import json, sys, h5py, numpy as np
t = json.load(open(sys.argv[1]))
les = {l["name"]: l for l in t["lesions"]}
m = les["hepatic_metastasis"]
assert m["kind"] == "echogenic" and abs(m["diameter_m"] - 0.02) < 1e-12
assert abs(m["volume_m3"] * 1e6 - 4.18879) < 1e-4
assert len(t["rib_boundary"]["left"]) > 20 and len(t["rib_boundary"]["right"]) > 20
assert t["provenance"]["created_utc"] == "2025-12-13T00:00:00Z"
with h5py.File(sys.argv[2], "r") as h:
    assert h.attrs["format"] == "robus-session"
    u = h["streams/ultrasound/frames"]
    assert u.shape[1:] == (64, 64) and u.shape[0] >= 5
    f = h["streams/wrench/force"][:]
    assert f.shape[1] == 3 and np.isfinite(f).all()
    assert len(h["annotations/organ"]) == 7
PY
# --tracker-noise-scale scales the tracker's pose noise only: the same dropouts, the poses off
# the exact ones (scale 0) by 0.2 mm per axis at scale 1 (MotionCapture's default), 0.4 mm at 2.
run_in "$WORK/c" freehand -o exact.h5 --time-scale 0.04 --no-images --seed 3 --tracker-noise-scale 0 && pass || fail "freehand noise 0"
run_in "$WORK/c" freehand -o noise2.h5 --time-scale 0.04 --no-images --seed 3 --tracker-noise-scale 2 && pass || fail "freehand noise 2"
/usr/bin/python3 - "$WORK/c/exact.h5" "$WORK/a/exam.h5" "$WORK/c/noise2.h5" <<'PY' && pass || fail "tracker noise scale"
import json, sys, h5py, numpy as np
h = [h5py.File(f, "r") for f in sys.argv[1:]]
st = [x["streams/probe_pose/status"][:] for x in h]
assert (st[0] == st[1]).all() and (st[0] == st[2]).all()
ok = st[0] == 1
p = [x["streams/probe_pose/position"][:][ok] for x in h]
for k, sd in ((1, 0.0002), (2, 0.0004)):
    d = (p[k] - p[0]).std(0)
    assert (abs(d - sd) < 0.15 * sd).all(), (k, d)
cfg = [json.loads(x["metadata/configuration"][()]) for x in h]
assert cfg[0]["pose_noise_m"] == 0 and abs(cfg[1]["pose_noise_m"] - 0.0002) < 1e-12, cfg[0]
PY
# The session feeds pod-extract.
"$BIN/pod-extract" "$WORK/a/exam.h5" -o "$WORK/pod.csv" --summary "$WORK/pod.json" -q && pass || fail "pod-extract on the exam"

# Off the skin the frame is black; the preview is a PNG.
run_in "$WORK/c" image --at 0.03,-0.05 --press -8 -o air.png && pass || fail "image in the air"
/usr/bin/python3 -c "
from PIL import Image; import sys
a = Image.open('$WORK/c/air.png'); s = Image.open('$WORK/a/soft.png')
import statistics
ma = sum(a.getdata()) / (a.width * a.height); ms = sum(s.getdata()) / (s.width * s.height)
assert ma < 1.0 and ms > 10.0, (ma, ms)" && pass || fail "black without contact"
run_in "$WORK/c" preview -o preview.png && file "$WORK/c/preview.png" | grep -q PNG && pass || fail "preview"

# Bad usage.
expect_exit 2 "$WORK/x.txt" "must be .pcd or .ply" -- "$S" cloud -o "$WORK/x.txt"
expect_exit 2 "$WORK/y.png" "not on the phantom" -- "$S" image --at 1,1 -o "$WORK/y.png"
expect_exit 2 "" "give -o SESSION.h5" -- "$S" freehand -o -
expect_exit 2 "$WORK/n.h5" "tracker-noise-scale" -- "$S" freehand -o "$WORK/n.h5" --tracker-noise-scale -1
expect_exit 2 "" "subcommand" -- "$S" -o "$WORK/z.json"
expect_exit 2 "$WORK/q.png" "--pose needs" -- "$S" image --pose 1,2,3 -o "$WORK/q.png"
finish
