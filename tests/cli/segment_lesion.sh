# segment-lesion on a generated volume (fixed seed): a 20 mm echogenic sphere in speckle.
source "$(dirname "$0")/lib.sh"
L="$BIN/segment-lesion"
/usr/bin/python3 - "$WORK/v.mha" "$WORK/v16.mha" "$WORK/missed.mha" "$WORK/cov.mha" "$WORK/cov-small.mha" <<'PY'
import sys, zlib, numpy as np
rng = np.random.default_rng(4)
n, sp = 100, 0.5
org = np.array([40.0, 60.0, -20.0]); c = org + np.array([24.0, 26.0, 25.0])
z, y, x = np.mgrid[0:n, 0:n, 0:n]
p = np.stack([x, y, z], -1) * sp + org
inside = np.linalg.norm(p - c, axis=-1) <= 10.0
v = np.where(inside, rng.normal(150, 25, inside.shape), rng.normal(80, 18, inside.shape)).clip(1, 255).astype(np.uint8)
def write(path, data, etype):
    d = zlib.compress(data.tobytes())
    h = (f"ObjectType = Image\nNDims = 3\nBinaryData = True\nBinaryDataByteOrderMSB = False\nCompressedData = True\n"
         f"CompressedDataSize = {len(d)}\nDimSize = {n} {n} {n}\nElementSpacing = {sp} {sp} {sp}\nElementType = {etype}\n"
         f"Offset = {org[0]} {org[1]} {org[2]}\nTransformMatrix = 1 0 0 0 1 0 0 0 1\nElementDataFile = LOCAL\n")
    open(path, "wb").write(h.encode() + d)
write(sys.argv[1], v, "MET_UCHAR")
write(sys.argv[2], v.astype(np.uint16), "MET_USHORT")
# Coverage masks (compound --coverage): every voxel imaged; one on a smaller grid.
write(sys.argv[4], np.ones_like(v), "MET_UCHAR")
n = 50
write(sys.argv[5], np.ones((n, n, n), np.uint8), "MET_UCHAR")
n = 100
# A sweep that missed the lesion: the half of the volume that holds it carries no ultrasound (0).
v[:, :, n // 2:] = 0
write(sys.argv[3], v, "MET_UCHAR")
PY
"$L" "$WORK/v.mha" --seed 65,85,6 -o "$WORK/m.mha" --report "$WORK/r.json" --mpr "$WORK/mpr.png" -q && pass || fail "run"
/usr/bin/python3 - "$WORK/r.json" "$WORK/mpr.png" "$WORK/m.mha" <<'PY' && pass || fail "figures"
import json, sys, math, zlib, numpy as np
from PIL import Image
r = json.load(open(sys.argv[1]))
truth = 4 / 3 * math.pi
print("sphere: mask %.3f cm3 (truth %.3f), bbox %.3f, d_eq %.2f mm" % (r["mask_volume_cm3"], truth, r["bbox_volume_cm3"], r["equivalent_diameter_mm"]))
assert abs(r["mask_volume_cm3"] - truth) < 0.1 * truth, r
assert abs(r["equivalent_diameter_mm"] - 20) < 1.0 and abs(r["bbox_volume_cm3"] - 8) < 1.2, r
assert max(abs(a - b) for a, b in zip(r["centroid_mm"], [64, 86, 5])) < 0.5, r["centroid_mm"]
assert r["provenance"]["tool"] == "segment-lesion"
im = Image.open(sys.argv[2]); assert im.size[0] >= 2.5 * im.size[1] and im.size[1] >= 256, im.size
a = np.asarray(im.convert("RGB")).astype(int)
assert ((a[..., 0] > 200) & (a[..., 1] < 60)).sum() > 100, "red contour drawn"
b = open(sys.argv[3], "rb").read(); i = b.index(b"ElementDataFile = LOCAL\n") + 24
m = np.frombuffer(zlib.decompress(b[i:]), np.uint8)
assert m.max() == 1 and abs(m.sum() * 0.125 / 1000 - r["mask_volume_cm3"]) < 1e-9
PY
# With a coverage mask that marks every voxel imaged the same lesion (no voxel of v is 0);
# a mask on another grid is refused, naming it.
"$L" "$WORK/v.mha" --seed 65,85,6 --coverage "$WORK/cov.mha" -o "$WORK/mc.mha" --report "$WORK/rc.json" -q && pass || fail "--coverage run"
/usr/bin/python3 -c "
import json, sys; a, b = (json.load(open(p)) for p in sys.argv[1:])
assert a['mask_volume_cm3'] == b['mask_volume_cm3'], (a['mask_volume_cm3'], b['mask_volume_cm3'])" "$WORK/r.json" "$WORK/rc.json" \
  && pass || fail "--coverage: same lesion"
expect_exit 2 "$WORK/o7.mha" "cov-small.mha: the coverage mask is not on the volume's grid" -- "$L" "$WORK/v.mha" --seed 65,85,6 \
  --coverage "$WORK/cov-small.mha" -o "$WORK/o7.mha"
expect_exit 2 "$WORK/o1.mha" "lies outside the volume" -- "$L" "$WORK/v.mha" --seed 0,0,0 -o "$WORK/o1.mha"
expect_exit 2 "$WORK/o2.mha" "--seed: expected 3" -- "$L" "$WORK/v.mha" --seed 1,2 -o "$WORK/o2.mha"
expect_exit 2 "$WORK/o3.mha" "v16.mha: ElementType MET_USHORT is not supported" -- "$L" "$WORK/v16.mha" --seed 65,85,6 -o "$WORK/o3.mha"
expect_exit 2 "$WORK/o4.mha" "--mpr must end in .png" -- "$L" "$WORK/v.mha" --seed 65,85,6 -o "$WORK/o4.mha" --mpr "$WORK/x.jpg"
expect_exit 2 "$WORK/o5.mha" "--seed lies outside the --roi" -- "$L" "$WORK/v.mha" --seed 65,85,6 -o "$WORK/o5.mha" --roi 40,60,-20,50,70,-10
# The seed where the volume holds no ultrasound: an error, unless the pipeline asks for the
# result "not imaged" (report imaged: false, an empty mask, the MPR at the seed, exit 0).
expect_exit 2 "$WORK/o6.mha" "empty part of the volume" -- "$L" "$WORK/missed.mha" --seed 65,85,6 -o "$WORK/o6.mha"
"$L" "$WORK/missed.mha" --seed 65,85,6 --not-imaged-ok -o "$WORK/m0.mha" --report "$WORK/r0.json" --mpr "$WORK/mpr0.png" -q \
  && pass || fail "--not-imaged-ok run"
/usr/bin/python3 - "$WORK/r0.json" "$WORK/m0.mha" "$WORK/mpr0.png" <<'PY' && pass || fail "not imaged: report and mask"
import json, sys, zlib, numpy as np
r = json.load(open(sys.argv[1]))
assert r["imaged"] is False and r["voxels"] == 0 and r["mask_volume_cm3"] == 0 and r["bbox_volume_cm3"] == 0, r
b = open(sys.argv[2], "rb").read(); i = b.index(b"ElementDataFile = LOCAL\n") + 24
m = np.frombuffer(zlib.decompress(b[i:]), np.uint8)
assert m.size > 1000 and m.max() == 0
import os; assert os.path.getsize(sys.argv[3]) > 1000
PY
python3 -c "import json,sys; assert json.load(open(sys.argv[1]))['imaged'] is True" "$WORK/r.json" && pass || fail "an imaged lesion's report says imaged"
finish
