# stereo-calibrate on OpenCV's public sample set and stereo-cloud on it and on a synthetic
# textured plane of known depth; the refusals of bad input (exit 2, the file named, no output).
source "$(dirname "$0")/lib.sh"
C="$BIN/stereo-calibrate"
S="$BIN/stereo-cloud"
D="$SRC/tests/data/stereo"
LEFT=$(ls "$D"/left*.jpg)
RIGHT=$(ls "$D"/right*.jpg)

# Figure 1: the 13 real pairs (9x6 inner corners; square 25 mm as OpenCV's saved file states).
"$C" --pattern chessboard --cols 9 --rows 6 --square 0.025 --left $LEFT --right $RIGHT \
  -o "$WORK/calib.json" --yaml "$WORK/calib.yaml" -q && pass || fail "calibrate the sample set"
/usr/bin/python3 - "$WORK/calib.json" "$SRC/schemas/stereo-calibration.schema.json" <<'PY' && pass || fail "calibration figures"
import json, sys, jsonschema
c = json.load(open(sys.argv[1]))
jsonschema.validate(c, json.load(open(sys.argv[2])))
assert c["pairs_used"] == 13 and len(c["pairs"]) == 13, c["pairs_used"]
assert 0.2 < c["rms_reprojection_px"] < 0.6, c["rms_reprojection_px"]
assert 3.0 < c["baseline_squares"] < 3.7 and abs(c["baseline_m"] - 0.025 * c["baseline_squares"]) < 1e-9, c["baseline_m"]
assert all(0 < p["rms_left_px"] < 2 and 0 < p["rms_right_px"] < 2 for p in c["pairs"])
assert c["provenance"]["tool"] == "stereo-calibrate"
PY
grep -q '^P2: !!opencv-matrix' "$WORK/calib.yaml" && grep -q '^baseline: ' "$WORK/calib.yaml" && pass || fail "yaml"

# A pair without a board: skipped with a warning naming it; --strict refuses it.
/usr/bin/python3 -c "
import sys
open(sys.argv[1], 'wb').write(b'P5\n640 480\n255\n' + bytes([128]) * 640 * 480)" "$WORK/blank.pgm"
err=$("$C" --cols 9 --rows 6 --square 0.025 --left $LEFT "$WORK/blank.pgm" --right $RIGHT "$D/right01.jpg" \
  -o "$WORK/calib14.json" 2>&1) && pass || fail "calibrate with a blank pair: $err"
grep -q "skipping pair .*blank.pgm.*board not found in the left image" <<<"$err" && pass || fail "no warning naming the blank: $err"
/usr/bin/python3 -c "
import json, sys; c = json.load(open(sys.argv[1]))
assert c['pairs_used'] == 13 and not c['pairs'][13]['used'] and 'blank.pgm' in c['pairs'][13]['left']" "$WORK/calib14.json" \
  && pass || fail "blank pair recorded as unused"
expect_exit 2 "$WORK/o1.json" "blank.pgm: board not found in the left image" -- \
  "$C" --cols 9 --rows 6 --square 0.025 --left $LEFT "$WORK/blank.pgm" --right $RIGHT "$D/right01.jpg" -o "$WORK/o1.json" --strict
expect_exit 2 "$WORK/o2.json" "pairs show the board, at least 3 are needed" -- \
  "$C" --cols 9 --rows 6 --square 0.025 --left "$D/left01.jpg" "$WORK/blank.pgm" --right "$D/right01.jpg" "$D/right02.jpg" \
  -o "$WORK/o2.json" --min-pairs 3
expect_exit 2 "$WORK/o3.json" "absent.png: cannot open" -- \
  "$C" --cols 9 --rows 6 --square 0.025 --left "$WORK/absent.png" --right "$D/right01.jpg" -o "$WORK/o3.json"
expect_exit 2 "$WORK/o4.json" "they must pair up" -- \
  "$C" --cols 9 --rows 6 --square 0.025 --left $LEFT --right "$D/right01.jpg" -o "$WORK/o4.json"
printf 'not an image' > "$WORK/text.png"
expect_exit 2 "$WORK/o5.json" "text.png: not an image" -- \
  "$C" --cols 9 --rows 6 --square 0.025 --left "$WORK/text.png" --right "$D/right01.jpg" -o "$WORK/o5.json"
expect_exit 2 "$WORK/o6.json" "--pattern" -- \
  "$C" --pattern circles --cols 9 --rows 6 --square 0.025 --left "$D/left01.jpg" --right "$D/right01.jpg" -o "$WORK/o6.json"
expect_exit 2 "$WORK/o7.json" "unknown ArUco dictionary" -- \
  "$C" --pattern charuco --dictionary DICT_9X9_1 --cols 9 --rows 6 --square 0.025 --left "$D/left01.jpg" --right "$D/right01.jpg" -o "$WORK/o7.json"
expect_exit 2 "$WORK/o8.json" "--square" -- \
  "$C" --cols 9 --rows 6 --square -1 --left "$D/left01.jpg" --right "$D/right01.jpg" -o "$WORK/o8.json"
expect_exit 2 "" "output exists" -- \
  "$C" --cols 9 --rows 6 --square 0.025 --left $LEFT --right $RIGHT -o "$WORK/calib.json"

# stereo-cloud on a real pair: organized 640x480, the left camera as viewpoint; the board at 0.3-1 m.
"$S" "$D/left01.jpg" "$D/right01.jpg" --calibration "$WORK/calib.json" -o "$WORK/real.pcd" -q && pass || fail "cloud of pair 01"
"$S" "$D/left01.jpg" "$D/right01.jpg" --calibration "$WORK/calib.yaml" -o "$WORK/real_dense.ply" --dense -q && pass || fail "dense cloud from the yaml"
cat > "$WORK/readpcd.py" <<'PY'
import sys, numpy as np
def read(path):
    b = open(path, "rb").read()
    i = b.index(b"DATA binary\n") + len(b"DATA binary\n")
    h = dict((l.split(" ", 1) + [""])[:2] for l in b[:i].decode().splitlines() if not l.startswith("#"))
    pts = np.frombuffer(b[i:], dtype=np.float32).reshape(-1, 4)
    return h, pts
PY
/usr/bin/python3 - "$WORK" <<'PY' && pass || fail "real cloud"
import sys, numpy as np; sys.path.insert(0, sys.argv[1]); from readpcd import read
h, p = read(sys.argv[1] + "/real.pcd")
assert h["WIDTH"] == "640" and h["HEIGHT"] == "480" and h["POINTS"] == "307200", h
assert h["VIEWPOINT"] == "0 0 0 1 0 0 0" and h["FIELDS"] == "x y z rgb", h
ok = np.isfinite(p[:, 2])
assert 0.15 < ok.mean() < 0.9, ok.mean()
z = np.median(p[ok, 2]); assert 0.2 < z < 1.0, z
PY

# A synthetic rectified pair: a textured plane at disparity 40 px, f = 500 px, B = 0.12 m -> Z = 1.5 m.
/usr/bin/python3 - "$WORK" <<'PY' && pass || fail "synthetic pair"
import sys, numpy as np
w, h, d = 400, 300, 40
rng = np.random.default_rng(3)
wide = rng.integers(0, 256, size=(h, w + d)).astype(np.float64)
wide = (wide + np.roll(wide, 1, 1) + np.roll(wide, 1, 0)) / 3  # a little smoothing
wide = wide.astype(np.uint8)
def pgm(path, img): open(path, "wb").write(b"P5\n%d %d\n255\n" % (img.shape[1], img.shape[0]) + img.tobytes())
pgm(sys.argv[1] + "/L.pgm", np.ascontiguousarray(wide[:, :w]))
pgm(sys.argv[1] + "/R.pgm", np.ascontiguousarray(wide[:, d:d + w]))
pgm(sys.argv[1] + "/small.pgm", np.ascontiguousarray(wide[:100, :100]))
def m(name, r, c, v): return "%s: !!opencv-matrix\n   rows: %d\n   cols: %d\n   dt: d\n   data: [ %s ]\n" % (name, r, c, ", ".join(repr(float(x)) for x in v))
K = [500, 0, 200, 0, 500, 150, 0, 0, 1]
open(sys.argv[1] + "/ideal.yaml", "w").write("%YAML:1.0\n---\nimage_width: 400\nimage_height: 300\n" + m("K1", 3, 3, K) +
    m("D1", 1, 5, [0] * 5) + m("K2", 3, 3, K) + m("D2", 1, 5, [0] * 5) + m("R", 3, 3, [1, 0, 0, 0, 1, 0, 0, 0, 1]) + m("T", 3, 1, [-0.12, 0, 0]))
PY
"$S" "$WORK/L.pgm" "$WORK/R.pgm" --calibration "$WORK/ideal.yaml" -o "$WORK/plane.pcd" --num-disparities 64 -q \
  && pass || fail "cloud of the synthetic plane"
/usr/bin/python3 - "$WORK" <<'PY' && pass || fail "plane depth"
import sys, numpy as np; sys.path.insert(0, sys.argv[1]); from readpcd import read
h, p = read(sys.argv[1] + "/plane.pcd")
assert h["WIDTH"] == "400" and h["HEIGHT"] == "300", h
z = p[:, 2].reshape(300, 400)
ok = np.isfinite(z)
assert ok[:, 40:].mean() > 0.85, ok[:, 40:].mean()
assert not ok[:, :30].any(), "depth where the right camera sees nothing"
err = np.abs(z[ok] - 1.5) * 1000
assert np.median(err) < 2.0 and np.percentile(err, 95) < 6.0, (np.median(err), np.percentile(err, 95))
PY
# Refusals: exit 2, the file named, no output.
expect_exit 2 "$WORK/c1.pcd" "small.pgm: image is 100x100, the calibration's is 400x300" -- \
  "$S" "$WORK/small.pgm" "$WORK/R.pgm" --calibration "$WORK/ideal.yaml" -o "$WORK/c1.pcd"
expect_exit 2 "$WORK/c2.pcd" "absent.pgm: cannot open" -- \
  "$S" "$WORK/L.pgm" "$WORK/absent.pgm" --calibration "$WORK/ideal.yaml" -o "$WORK/c2.pcd"
printf '{"format": "robus-stereo-calibration", "board": 3}' > "$WORK/bad.json"
expect_exit 2 "$WORK/c3.pcd" "bad.json: does not match schema" -- \
  "$S" "$WORK/L.pgm" "$WORK/R.pgm" --calibration "$WORK/bad.json" -o "$WORK/c3.pcd"
printf '%%YAML:1.0\n---\nimage_width: 400\nimage_height: 300\n' > "$WORK/bad.yaml"
expect_exit 2 "$WORK/c4.pcd" "bad.yaml: K1: missing" -- \
  "$S" "$WORK/L.pgm" "$WORK/R.pgm" --calibration "$WORK/bad.yaml" -o "$WORK/c4.pcd"
expect_exit 2 "$WORK/c5.ply" "output must end in .pcd" -- \
  "$S" "$WORK/L.pgm" "$WORK/R.pgm" --calibration "$WORK/ideal.yaml" -o "$WORK/c5.ply"
expect_exit 2 "$WORK/c6.pcd" "--num-disparities" -- \
  "$S" "$WORK/L.pgm" "$WORK/R.pgm" --calibration "$WORK/ideal.yaml" -o "$WORK/c6.pcd" --num-disparities 50
expect_exit 2 "$WORK/c7.pcd" "text.png: not an image" -- \
  "$S" "$WORK/text.png" "$WORK/R.pgm" --calibration "$WORK/ideal.yaml" -o "$WORK/c7.pcd"
finish
