# stereo-cloud on sequences of the phantom's static scene (phantom-sim stereo-pair --noise-seed: the
# same scene and texture, new pixel noise): one cloud per pair under an output pattern, one cloud
# fused over the pairs with less error against the true skin than one pair's; the refusals of bad
# sequences (exit 2, the file named, no cloud written, not even of the good pairs).
source "$(dirname "$0")/lib.sh"
P="$BIN/phantom-sim"
S="$BIN/stereo-cloud"
mkdir -p "$WORK/seq"
for k in 1 2 3; do
  "$P" stereo-pair --noise-seed $k --noise 4 -o "$WORK/seq/L_$k.png" --right "$WORK/seq/R_$k.png" --rig "$WORK/rig_$k.json" -q \
    || fail "stereo-pair --noise-seed $k"
done
cmp -s "$WORK/seq/L_1.png" "$WORK/seq/L_2.png" && fail "--noise-seed changes nothing"
/usr/bin/python3 -c "
import json, sys; a, b = (json.load(open(p)) for p in sys.argv[1:3])
assert a['left_camera_to_phantom'] == b['left_camera_to_phantom'] and a['noise_seed'] == 1 and b['noise_seed'] == 2" \
  "$WORK/rig_1.json" "$WORK/rig_2.json" && pass || fail "rig of the noise seeds"
RIG="$WORK/rig_1.json"

# One cloud per pair: -o a pattern, the pairs from lists or from input patterns, numbered from --first.
mkdir -p "$WORK/out"
"$S" --left "$WORK"/seq/L_{1,2,3}.png --right "$WORK"/seq/R_{1,2,3}.png --calibration "$RIG" \
  -o "$WORK/out/cloud_%02d.pcd" -q && pass || fail "one cloud per pair"
[ "$(ls "$WORK/out")" = "$(printf 'cloud_00.pcd\ncloud_01.pcd\ncloud_02.pcd')" ] && pass || fail "per-pair names: $(ls "$WORK/out")"
grep -aq "^# pair 2 of 3: .*L_3.png / .*R_3.png" "$WORK/out/cloud_02.pcd" && grep -aq '"tool":"stereo-cloud"' "$WORK/out/cloud_02.pcd" \
  && pass || fail "per-pair provenance"
"$S" --left "$WORK/seq/L_%d.png" --right "$WORK/seq/R_%d.png" --first 1 --calibration "$RIG" --dense \
  -o "$WORK/out/dense_%d.pcd" -q && pass || fail "input patterns"
[ "$(ls "$WORK/out" | grep dense)" = "$(printf 'dense_1.pcd\ndense_2.pcd\ndense_3.pcd')" ] && pass || fail "pattern names: $(ls "$WORK/out")"
"$S" "$WORK/seq/L_1.png" "$WORK/seq/R_1.png" --calibration "$RIG" -o "$WORK/single.pcd" -q \
  && cmp -s <(tail -c 4915200 "$WORK/single.pcd") <(tail -c 4915200 "$WORK/out/cloud_00.pcd") && pass || fail "a pair of the sequence = the pair alone"

# One fused cloud: organized, and closer to the true skin than one pair.
"$S" --left "$WORK"/seq/L_{1,2,3}.png --right "$WORK"/seq/R_{1,2,3}.png --calibration "$RIG" --fuse \
  -o "$WORK/fused.pcd" 2>"$WORK/fuse.log" && pass || fail "fuse: $(cat "$WORK/fuse.log")"
grep -q "fused 3 pairs" "$WORK/fuse.log" && pass || fail "fuse log: $(cat "$WORK/fuse.log")"
grep -aq "^# fused: per-pixel median of the disparities of 3 pairs" "$WORK/fused.pcd" && pass || fail "fused provenance"
"$S" --left "$WORK"/seq/L_{1,2,3}.png --right "$WORK"/seq/R_{1,2,3}.png --calibration "$RIG" --fuse --dense \
  -o "$WORK/fused_dense.pcd" -q && pass || fail "fuse --dense"
"$S" "$WORK/seq/L_1.png" "$WORK/seq/R_1.png" --calibration "$RIG" --dense -o "$WORK/single_dense.pcd" -q || fail "single dense"
"$P" stereo-error "$WORK/single_dense.pcd" --rig "$RIG" -o "$WORK/e_single.json" -q && \
"$P" stereo-error "$WORK/fused_dense.pcd" --rig "$RIG" -o "$WORK/e_fused.json" -q && pass || fail "stereo-error"
/usr/bin/python3 - "$WORK" <<'PY' && pass || fail "fused error below a single pair's"
import json, sys
w = sys.argv[1]
s, f = (json.load(open(w + "/e_%s.json" % n)) for n in ("single", "fused"))
b = open(w + "/fused.pcd", "rb").read(4000).decode("latin-1")
assert "WIDTH 640\n" in b and "HEIGHT 480\n" in b and "POINTS 307200\n" in b
assert f["on_skin"] > 0.9 * s["on_skin"], (f["on_skin"], s["on_skin"])
assert f["mean_abs_error_m"] < 0.98 * s["mean_abs_error_m"], (f["mean_abs_error_m"], s["mean_abs_error_m"])
assert f["p95_abs_error_m"] < 0.95 * s["p95_abs_error_m"], (f["p95_abs_error_m"], s["p95_abs_error_m"])
PY

# Refusals: exit 2, the file named, nothing written (not even the good pairs' clouds).
mkdir -p "$WORK/bad"
expect_exit 2 "$WORK/bad/c_00.pcd" "3 left and 2 right images: they must pair up" -- \
  "$S" --left "$WORK"/seq/L_{1,2,3}.png --right "$WORK"/seq/R_{1,2}.png --calibration "$RIG" -o "$WORK/bad/c_%02d.pcd"
/usr/bin/python3 -c "
import sys
open(sys.argv[1], 'wb').write(b'P5\n320 480\n255\n' + bytes([128]) * 320 * 480)" "$WORK/seq/narrow.pgm"
expect_exit 2 "$WORK/bad/c_00.pcd" "narrow.pgm: image is 320x480, the sequence's first frame is 640x480" -- \
  "$S" --left "$WORK"/seq/L_{1,2,3}.png --right "$WORK"/seq/R_1.png "$WORK/seq/narrow.pgm" "$WORK"/seq/R_3.png \
  --calibration "$RIG" -o "$WORK/bad/c_%02d.pcd"
printf 'not an image' > "$WORK/seq/text.png"
expect_exit 2 "$WORK/bad/f.pcd" "text.png: not an image" -- \
  "$S" --left "$WORK"/seq/L_{1,2,3}.png --right "$WORK"/seq/R_{1,2}.png "$WORK/seq/text.png" --calibration "$RIG" \
  --fuse -o "$WORK/bad/f.pcd"
expect_exit 2 "$WORK/bad/c_00.pcd" "absent.png: cannot open" -- \
  "$S" --left "$WORK"/seq/L_{1,2}.png "$WORK/seq/absent.png" --right "$WORK"/seq/R_{1,2,3}.png --calibration "$RIG" -o "$WORK/bad/c_%02d.pcd"
expect_exit 2 "$WORK/seq/none_0.png" "none_0.png: no such file (the first of the left pattern" -- \
  "$S" --left "$WORK/seq/none_%d.png" --right "$WORK/seq/R_%d.png" --calibration "$RIG" -o "$WORK/bad/c_%02d.pcd"
expect_exit 2 "$WORK/bad/one.pcd" "3 pairs: give -o a pattern" -- \
  "$S" --left "$WORK"/seq/L_{1,2,3}.png --right "$WORK"/seq/R_{1,2,3}.png --calibration "$RIG" -o "$WORK/bad/one.pcd"
expect_exit 2 "" "--fuse writes one cloud" -- \
  "$S" --left "$WORK"/seq/L_{1,2,3}.png --right "$WORK"/seq/R_{1,2,3}.png --calibration "$RIG" --fuse -o "$WORK/bad/c_%02d.pcd"
expect_exit 2 "" "output exists" -- \
  "$S" --left "$WORK"/seq/L_{1,2,3}.png --right "$WORK"/seq/R_{1,2,3}.png --calibration "$RIG" -o "$WORK/out/cloud_%02d.pcd"
[ -z "$(ls "$WORK/bad")" ] && pass || fail "bad runs left $(ls "$WORK/bad")"
finish
