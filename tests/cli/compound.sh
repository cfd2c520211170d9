# compound end to end on PLUS's N-wire freehand sweep with its PLUS configuration (against the
# volume PLUS reconstructed), threads, formats, options, and refusals of bad input.
source "$(dirname "$0")/lib.sh"
C="$BIN/compound"
PLUS="$SRC/examples/plus"
SEQ="$PLUS/NwirePhantomFreehand.igs.mha"
CFG="$PLUS/PlusDeviceSet_NwirePhantomFreehand_vtkVolumeReconstructorTest2.xml"
REF="$PLUS/NwirePhantomFreehandReconstructed.mha"

cat > "$WORK/vol.py" <<'PY'
import sys, zlib, gzip, numpy as np
def read(p):
    b = open(p, "rb").read()
    if b.startswith(b"NRRD"):
        i = b.index(b"\n\n") + 2
        h = {}
        for l in b[:i].decode().splitlines()[1:]:
            if ": " in l and not l.startswith("#"): k, v = l.split(": ", 1); h[k] = v
        dims = [int(x) for x in h["sizes"].split()]
        d = gzip.decompress(b[i:]) if h["encoding"] == "gzip" else b[i:]
        org = np.array([float(x) for x in h["space origin"].strip("()").split(",")])
        sp = np.array([float(v.strip("()").split(",")[k]) for k, v in enumerate(h["space directions"].split())])
    else:
        i = b.index(b"ElementDataFile = LOCAL\n") + 24
        h = dict(l.split(" = ", 1) for l in b[:i].decode("latin1").splitlines() if " = " in l)
        dims = [int(x) for x in h["DimSize"].split()]
        d = zlib.decompress(b[i:]) if h.get("CompressedData") == "True" else b[i:]
        org = np.array([float(x) for x in h["Offset"].split()])
        sp = np.array([float(x) for x in h["ElementSpacing"].split()])
    return np.frombuffer(d, np.uint8)[: np.prod(dims)].reshape(dims[::-1]), org, sp
PY

# A 12-frame cut of the sweep for the option and error cases (fast).
/usr/bin/python3 - "$SEQ" "$WORK/cut.mha" <<'PY'
import sys, re, zlib
b = open(sys.argv[1], "rb").read(); i = b.index(b"ElementDataFile = LOCAL\n") + 24
head, data = b[:i].decode("latin1"), zlib.decompress(b[i:])
keep = 12
lines = [l for l in head.splitlines() if not (l.startswith("Seq_Frame") and int(l[9:13]) >= keep)]
h = "\n".join(lines) + "\n"
d = zlib.compress(data[: 820 * 616 * keep])
h = h.replace("DimSize = 820 616 97", f"DimSize = 820 616 {keep}")
h = re.sub(r"CompressedDataSize = \d+", f"CompressedDataSize = {len(d)}", h)
open(sys.argv[2], "wb").write(h.encode("latin1") + d)
PY
CUT="$WORK/cut.mha"

# Figure 1: PLUS's configuration unchanged -> PLUS's volume, voxel for voxel.
"$C" "$SEQ" --plus-config "$CFG" -o "$WORK/n1.mha" --report "$WORK/n1.json" -q && pass || fail "N-wire run"
/usr/bin/python3 - "$WORK/n1.mha" "$REF" "$WORK/n1.json" <<'PY' && pass || fail "N-wire equals PLUS"
import sys, json, numpy as np
sys.path.insert(0, sys.argv[1].rsplit("/", 1)[0]); from vol import read
a, oa, sa = read(sys.argv[1]); r, orr, sr = read(sys.argv[2])
assert a.shape == r.shape == (74, 104, 101), (a.shape, r.shape)
assert np.allclose(oa, orr, atol=1e-3) and np.allclose(sa, 0.5), (oa, orr, sa)
nz = r > 0
both = nz & (a > 0)
cov = both.sum() / nz.sum(); mad = np.abs(a[both].astype(int) - r[both]).mean()
print(f"N-wire: PLUS non-empty {nz.sum()}, robus fills {both.sum()} (share {cov:.4f}), MAD {mad:.4f}, differing voxels {np.count_nonzero(a != r)}")
assert cov >= 0.995 and mad <= 1.0 and np.count_nonzero(a != r) == 0
j = json.load(open(sys.argv[3]))
assert j["frames_inserted"] == 97 and j["interpolation"] == "linear" and j["compounding"] == "mean", j
assert j["shadows"] == {"excluded": False, "pixels": 0, "share": 0.0}, j["shadows"]  # a PLUS configuration: PLUS's volume
PY
# Two threads: the same volume (bytes of the voxel data) as one; NRRD holds the same voxels.
"$C" "$SEQ" --plus-config "$CFG" -o "$WORK/n2.nrrd" --threads 2 -q && pass || fail "2 threads nrrd"
"$C" "$CUT" --plus-config "$CFG" -o "$WORK/nn1.mha" --interpolation nearest --compounding max --report "$WORK/nn1.json" -q && \
"$C" "$CUT" --plus-config "$CFG" -o "$WORK/nn2.mha" --interpolation nearest --compounding max --threads 2 -q && pass || fail "nearest max"
/usr/bin/python3 - "$WORK" <<'PY' && pass || fail "threads and formats agree"
import sys, numpy as np
sys.path.insert(0, sys.argv[1]); from vol import read
w = sys.argv[1]
a, oa, _ = read(f"{w}/n1.mha"); b, ob, _ = read(f"{w}/n2.nrrd")
assert np.array_equal(a, b) and np.allclose(oa, ob), "nrrd, 2 threads"
c, _, _ = read(f"{w}/nn1.mha"); d, _, _ = read(f"{w}/nn2.mha")
assert np.array_equal(c, d) and (c > 0).sum() > 500, (c > 0).sum()
assert c.max() > 0
PY
# Options: spacing, clip, hole filling (fills more voxels), extent.
"$C" "$CUT" --plus-config "$CFG" -o "$WORK/s1.mha" --interpolation nearest --spacing 1 --report "$WORK/s1.json" -q && pass || fail "--spacing"
"$C" "$CUT" --plus-config "$CFG" -o "$WORK/h.mha" --interpolation nearest --fill-holes --report "$WORK/h.json" -q && pass || fail "--fill-holes"
"$C" "$CUT" --plus-config "$CFG" -o "$WORK/c.mha" --interpolation nearest --clip 300,100,200,200 --report "$WORK/c.json" -q && pass || fail "--clip"
"$C" "$CUT" --plus-config "$CFG" -o "$WORK/e.mha" --interpolation nearest --extent -10,-120,-40,10,-100,-20 --report "$WORK/e.json" -q && pass || fail "--extent"
/usr/bin/python3 - "$WORK" <<'PY' && pass || fail "option figures"
import json, sys
w = sys.argv[1]
s1, h, c, e, nn1 = (json.load(open(f"{w}/{k}.json")) for k in ("s1", "h", "c", "e", "nn1"))
assert s1["spacing_mm"] == [1, 1, 1] and all(abs(a - (b - 1) / 2 - 1) <= 1 for a, b in zip(s1["size"], nn1["size"])), (s1["size"], nn1["size"])
assert s1["frames_inserted"] == 12
assert h["holes_filled"] > 10000 and h["voxels_filled"] == nn1["voxels_filled"] + h["holes_filled"], (h, nn1)
assert all(cs < ns for cs, ns in zip(c["size"], nn1["size"])), (c["size"], nn1["size"])
assert e["size"] == [41, 41, 41] and e["origin_mm"] == [-10, -120, -40], e
PY

# --coverage: which voxels hold ultrasound (1), on the volume's grid; the volume is the same.
"$C" "$CUT" --plus-config "$CFG" -o "$WORK/hc.mha" --interpolation nearest --fill-holes --coverage "$WORK/hc-cov.mha" -q \
  && pass || fail "--coverage run"
/usr/bin/python3 - "$WORK" <<'PY' && pass || fail "--coverage mask"
import json, sys, zlib
w = sys.argv[1]
def read(p):
    b = open(p, "rb").read(); i = b.index(b"ElementDataFile = LOCAL\n") + 24
    head = dict(l.split(" = ", 1) for l in b[:i].decode().splitlines() if " = " in l)
    return head, zlib.decompress(b[i:]) if head.get("CompressedData") == "True" else b[i:]
hv, v = read(f"{w}/h.mha"); hc, vc = read(f"{w}/hc.mha"); hm, m = read(f"{w}/hc-cov.mha")
assert v == vc, "the volume is the same with --coverage"
assert all(hm[k] == hv[k] for k in ("DimSize", "ElementSpacing", "Offset")), (hm, hv)
assert set(m) <= {0, 1} and all(c for x, c in zip(v, m) if x), "every non-zero voxel is covered"
assert sum(m) == json.load(open(f"{w}/h.json"))["voxels_filled"], (sum(m),)
PY

# Bad input: exit 2, a clear message, no volume left behind.
/usr/bin/python3 - "$CUT" "$CFG" "$WORK" <<'PY'
import sys, re
seq, cfg, w = sys.argv[1:]
b = open(seq, "rb").read(); i = b.index(b"ElementDataFile = LOCAL\n") + 24
head, data = b[:i].decode("latin1"), b[i:]
put = lambda n, h, d=data: open(f"{w}/{n}", "wb").write(h.encode("latin1") + d)
put("noref.mha", re.sub(r"Seq_Frame\d+_ReferenceToTrackerTransform(Status)? = [^\n]*\n", "", head))
put("short.mha", head.replace("DimSize = 820 616 12", "DimSize = 820 620 12"))
put("sing.mha", re.sub(r"(Seq_Frame\d+_ProbeToTrackerTransform) = [^\n]*", r"\1 = 1 0 0 0 0 1 0 0 0 0 0 0 0 0 0 1", head))
x = open(cfg).read()
open(f"{w}/broken.xml", "w").write(x.replace("</CoordinateDefinitions>", ""))
open(f"{w}/mode.xml", "w").write(x.replace('CompoundingMode="MEAN"', 'CompoundingMode="MEDIAN"'))
open(f"{w}/singular.xml", "w").write(re.sub(r'Matrix="-0.0094[^"]*"', 'Matrix="0 0 0 1 0 0 0 1 0 0 0 1 0 0 0 1"', x))
open(f"{w}/norecon.xml", "w").write(re.sub(r"<VolumeReconstruction[^>]*/>", "", x))
# LINEAR with the FULL optimisation (given, or PLUS's default when absent) runs PLUS's
# fixed-point splat; a PLUS configuration robus cannot reproduce exactly is refused: an
# optimised fan clipping, an OutputExtent not starting at 0.
open(f"{w}/linfull.xml", "w").write(x.replace('Optimization="NONE"', 'Optimization="FULL"'))
open(f"{w}/lindefault.xml", "w").write(x.replace('Optimization="NONE" ', ''))
open(f"{w}/extent.xml", "w").write(x.replace('OutputSpacing="0.5 0.5 0.5"', 'OutputSpacing="0.5 0.5 0.5" OutputOrigin="-30 -140 -60" OutputExtent="2 100 0 100 0 70"'))
open(f"{w}/fanpartial.xml", "w").write(x.replace('Optimization="NONE"', 'Optimization="PARTIAL" FanAnglesDeg="-30 30" FanOriginPixel="410 0"'))
PY
expect_exit 2 "$WORK/b1.mha" "no transform chain from Image to Reference" -- "$C" "$WORK/noref.mha" --plus-config "$CFG" -o "$WORK/b1.mha"
expect_exit 2 "$WORK/b2.mha" "no transform chain from Image to Reference" -- "$C" "$CUT" -o "$WORK/b2.mha" --reference Reference
expect_exit 2 "$WORK/b3.mha" "short.mha: compressed data is corrupt or truncated" -- "$C" "$WORK/short.mha" --plus-config "$CFG" -o "$WORK/b3.mha"
expect_exit 2 "$WORK/b4.mha" "sing.mha: Seq_Frame0000_ProbeToTrackerTransform: matrix is not invertible" -- "$C" "$WORK/sing.mha" --plus-config "$CFG" -o "$WORK/b4.mha"
expect_exit 2 "$WORK/b5.mha" "broken.xml: line" -- "$C" "$CUT" --plus-config "$WORK/broken.xml" -o "$WORK/b5.mha"
expect_exit 2 "$WORK/b6.mha" "CompoundingMode=\"MEDIAN\" is not one of" -- "$C" "$CUT" --plus-config "$WORK/mode.xml" -o "$WORK/b6.mha"
expect_exit 2 "$WORK/b7.mha" "singular.xml: line" -- "$C" "$CUT" --plus-config "$WORK/singular.xml" -o "$WORK/b7.mha"
expect_exit 2 "$WORK/b8.mha" "no <VolumeReconstruction> element" -- "$C" "$CUT" --plus-config "$WORK/norecon.xml" -o "$WORK/b8.mha"
expect_exit 2 "$WORK/b18.mha" "fanpartial.xml: line" -- "$C" "$CUT" --plus-config "$WORK/fanpartial.xml" -o "$WORK/b18.mha"
"$C" "$CUT" --plus-config "$WORK/linfull.xml" -o "$WORK/lf1.mha" -q && pass || fail "LINEAR FULL"
"$C" "$CUT" --plus-config "$WORK/lindefault.xml" -o "$WORK/lf2.mha" -q && pass || fail "LINEAR without Optimization"
"$C" "$CUT" --plus-config "$CFG" -o "$WORK/lf0.mha" -q && pass || fail "LINEAR NONE on the cut"
/usr/bin/python3 - "$WORK/lf1.mha" "$WORK/lf2.mha" "$WORK/lf0.mha" <<'PY' && pass || fail "LINEAR FULL: the default, close to NONE"
import sys, numpy as np
sys.path.insert(0, sys.argv[1].rsplit("/", 1)[0]); from vol import read
full, default, none = (read(p)[0].astype(int) for p in sys.argv[1:])
assert (full == default).all(), "no Optimization attribute is FULL"
d = np.abs(full - none)
# Fixed-point weights move few voxels, mostly by a grey level or two (a weight below 1/32768
# rounds to 0 in fixed point: such a pixel leaves an otherwise unreached voxel empty).
assert (d > 0).any() and (d > 0).mean() < 0.02 and np.median(d[d > 0]) <= 2, ((d > 0).mean(), np.median(d[d > 0]))
PY
expect_exit 2 "$WORK/b19.mha" "extent.xml: line 53: <VolumeReconstruction> OutputExtent=\"2 100 0 100 0 70\" does not start at 0" -- "$C" "$CUT" --plus-config "$WORK/extent.xml" -o "$WORK/b19.mha"
expect_exit 2 "$WORK/b9.mha" "absent.xml: cannot open" -- "$C" "$CUT" --plus-config "$WORK/absent.xml" -o "$WORK/b9.mha"
expect_exit 2 "$WORK/b10.mha" "lies outside the 820x616 frames" -- "$C" "$CUT" --plus-config "$CFG" -o "$WORK/b10.mha" --clip 900,10,20,20
expect_exit 2 "$WORK/b11.mha" "--clip: expected X,Y,W,H" -- "$C" "$CUT" --plus-config "$CFG" -o "$WORK/b11.mha" --clip 1,2,3
expect_exit 2 "$WORK/b12.png" "output must end in .mha or .nrrd" -- "$C" "$CUT" --plus-config "$CFG" -o "$WORK/b12.png"
printf 'x' > "$WORK/tiny.png"
/usr/bin/python3 -c "from PIL import Image; Image.new('L', (100, 100), 255).save('$WORK/mask.png')"
expect_exit 2 "$WORK/b13.mha" "mask is 100x100, the frames are 820x616" -- "$C" "$CUT" --plus-config "$CFG" -o "$WORK/b13.mha" --mask "$WORK/mask.png"
expect_exit 2 "$WORK/b14.mha" "--shadows" -- "$C" "$CUT" --plus-config "$CFG" -o "$WORK/b14.mha" --shadows sometimes
expect_exit 2 "$WORK/b15.mha" "--shadow-threshold" -- "$C" "$CUT" --plus-config "$CFG" -o "$WORK/b15.mha" --shadow-threshold 2
expect_exit 2 "" "output exists" -- "$C" "$SEQ" --plus-config "$CFG" -o "$WORK/n1.mha"
finish
