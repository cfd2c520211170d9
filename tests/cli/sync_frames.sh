# sync-frames end to end (session and PLUS sequence inputs; .h5, .mha, .nrrd outputs) and its
# refusals of malformed input.
source "$(dirname "$0")/lib.sh"
S="$BIN/sync-frames"
C="$BIN/compound"
EX="$SRC/examples"
PLUS="$EX/plus"

# Session (120 Hz poses, images at their own times) -> PLUS sequence and back to a session.
"$S" "$EX/session_small.h5" -o "$WORK/t.mha" --report "$WORK/r.json" -q && pass || fail "session -> mha"
"$S" "$EX/session_small.h5" -o "$WORK/t.h5" -q && pass || fail "session -> h5"
"$S" "$EX/session_small.h5" -o "$WORK/t.nrrd" -q && pass || fail "session -> nrrd"
/usr/bin/python3 - "$WORK/r.json" "$WORK/t.mha" "$WORK/t.h5" "$EX/session_small.h5" <<'PY' && pass || fail "session figures"
import json, sys, h5py, numpy as np
r = json.load(open(sys.argv[1]))
assert r["frames_total"] == 8 and r["frames_valid"] == 8 and r["frames_excluded"] == 0, r
head = open(sys.argv[2], "rb").read(200000).split(b"ElementDataFile")[0].decode()
assert "Seq_Frame0007_ProbeToPhantomTransform =" in head and "Seq_Frame0000_ImageToProbeTransform =" in head, head[:500]
assert "DimSize = 820 616 8" in head
t = h5py.File(sys.argv[3], "r"); s = h5py.File(sys.argv[4], "r")
tu, tp = t["streams/ultrasound/t"][:], t["streams/probe_pose/t"][:]
assert np.array_equal(tu, tp), "one pose per image, at the image time"
# The interpolated pose equals linear interpolation of the recorded positions (mm-level check).
pt, pp = s["streams/probe_pose/t"][:], s["streams/probe_pose/position"][:]
for k in range(3):
    ref = np.interp(tu, pt, pp[:, k])
    assert np.max(np.abs(ref - t["streams/probe_pose/position"][:, k])) < 1e-9
assert "frame_sync" in t["metadata"]
PY
# The synchronised session and the PLUS sequence compound to the same volume.
"$C" "$WORK/t.h5" -o "$WORK/a.mha" --spacing 1 -q && "$C" "$WORK/t.mha" -o "$WORK/b.mha" --spacing 1 -q && pass || fail "compound both"
/usr/bin/python3 - "$WORK/a.mha" "$WORK/b.mha" <<'PY' && pass || fail "h5 and mha give the same volume"
import sys, zlib, numpy as np
def vox(p):
    b = open(p, "rb").read(); i = b.index(b"ElementDataFile = LOCAL\n") + 24
    return np.frombuffer(zlib.decompress(b[i:]), np.uint8)
a, b = vox(sys.argv[1]), vox(sys.argv[2])
assert a.size == b.size and a.size > 1000, (a.size, b.size)
assert np.count_nonzero(a != b) <= a.size * 1e-4, np.count_nonzero(a != b)  # 6-digit matrices in the .mha
PY
# PLUS sequence in: offset 0 keeps every recorded pose; a 100 s offset leaves none.
"$S" "$PLUS/NwirePhantomFreehand.igs.mha" -o "$WORK/n.nrrd" --report "$WORK/n.json" -q && pass || fail "plus -> nrrd"
/usr/bin/python3 -c "import json; r=json.load(open('$WORK/n.json')); assert r['frames_valid']==97, r" && pass || fail "plus counts"
expect_exit 2 "$WORK/late.mha" "no frame has a usable pose" -- "$S" "$PLUS/NwirePhantomFreehand.igs.mha" -o "$WORK/late.mha" --time-offset 100
# A gap in the pose stream: frames across it are flagged and counted.
/usr/bin/python3 - "$EX/session_small.h5" "$WORK/gap.h5" <<'PY'
import h5py, shutil, sys, numpy as np
shutil.copy(sys.argv[1], sys.argv[2])
with h5py.File(sys.argv[2], "a") as h:
    t = h["streams/ultrasound/t"][:]
    pt = h["streams/probe_pose/t"][:]
    st = h["streams/probe_pose/status"][:]
    st[(pt > t[3] - 0.05) & (pt < t[3] + 0.05)] = 0   # tracker dropout around image 3
    h["streams/probe_pose/status"][:] = st
PY
"$S" "$WORK/gap.h5" -o "$WORK/gap.mha" --report "$WORK/gap.json" -q && pass || fail "gap run"
/usr/bin/python3 -c "
import json; r=json.load(open('$WORK/gap.json'))
assert r['frames_valid']==7 and r['invalid_neighbour']==1 and r['frames_excluded']==1, r" && pass || fail "dropout flagged"
"$S" "$WORK/gap.h5" -o "$WORK/gap2.mha" --report "$WORK/gap2.json" --max-gap 0.003 -q
/usr/bin/python3 -c "
import json; r=json.load(open('$WORK/gap2.json'))
assert r['gap'] >= 1 and r['frames_valid'] < 7, r" && pass || fail "--max-gap"

# Malformed input: exit 2, the file named, no output left. A 12-frame cut keeps it fast.
/usr/bin/python3 - "$PLUS/NwirePhantomFreehand.igs.mha" "$WORK/cut.mha" <<'PY'
import sys, re, zlib
b = open(sys.argv[1], "rb").read(); i = b.index(b"ElementDataFile = LOCAL\n") + 24
head, data = b[:i].decode("latin1"), zlib.decompress(b[i:])
keep = 12
h = "\n".join(l for l in head.splitlines() if not (l.startswith("Seq_Frame") and int(l[9:13]) >= keep)) + "\n"
d = zlib.compress(data[: 820 * 616 * keep])
h = h.replace("DimSize = 820 616 97", f"DimSize = 820 616 {keep}")
h = re.sub(r"CompressedDataSize = \d+", f"CompressedDataSize = {len(d)}", h)
open(sys.argv[2], "wb").write(h.encode("latin1") + d)
PY
M="$WORK/cut.mha"
/usr/bin/python3 - "$M" "$WORK" <<'PY'
import sys, re
src, w = sys.argv[1], sys.argv[2]
b = open(src, "rb").read()
i = b.index(b"ElementDataFile = LOCAL\n") + 24
head, data = b[:i].decode("latin1"), b[i:]
def put(name, h, d=data):
    open(f"{w}/{name}", "wb").write(h.encode("latin1") + d)
put("truncated.mha", head, data[: len(data) // 2])
put("nots.mha", head.replace("Seq_Frame0005_Timestamp", "Seq_Frame0005_Timestump"))
put("badmat.mha", re.sub(r"Seq_Frame0004_ProbeToTrackerTransform = [^\n]*", "Seq_Frame0004_ProbeToTrackerTransform = 1 0 0", head))
put("singular.mha", re.sub(r"Seq_Frame0004_ProbeToTrackerTransform = [^\n]*", "Seq_Frame0004_ProbeToTrackerTransform = 0 0 0 1 0 0 0 2 0 0 0 3 0 0 0 1", head))
put("dims.mha", head.replace("DimSize = 820 616 12", "DimSize = 820 616 13"))
put("type.mha", head.replace("MET_UCHAR", "MET_FLOAT"))
put("back.mha", re.sub(r"Seq_Frame0010_Timestamp = [^\n]*", "Seq_Frame0010_Timestamp = 1.0", head))
PY
printf 'not a sequence\n' > "$WORK/text.mha"
expect_exit 2 "$WORK/o1.mha" "truncated.mha: compressed data is corrupt or truncated" -- "$S" "$WORK/truncated.mha" -o "$WORK/o1.mha"
expect_exit 2 "$WORK/o2.mha" "nots.mha: Seq_Frame0005_Timestamp: missing" -- "$S" "$WORK/nots.mha" -o "$WORK/o2.mha"
expect_exit 2 "$WORK/o3.mha" "badmat.mha: Seq_Frame0004_ProbeToTrackerTransform: expected 16 numbers" -- "$S" "$WORK/badmat.mha" -o "$WORK/o3.mha"
expect_exit 2 "$WORK/o4.mha" "singular.mha: Seq_Frame0004_ProbeToTrackerTransform: matrix is not invertible" -- "$S" "$WORK/singular.mha" -o "$WORK/o4.mha"
expect_exit 2 "$WORK/o5.mha" "dims.mha:" -- "$S" "$WORK/dims.mha" -o "$WORK/o5.mha"
expect_exit 2 "$WORK/o6.mha" "type.mha: ElementType MET_FLOAT is not supported" -- "$S" "$WORK/type.mha" -o "$WORK/o6.mha"
expect_exit 2 "$WORK/o7.mha" "back.mha: Seq_Frame0010_Timestamp: goes back in time" -- "$S" "$WORK/back.mha" -o "$WORK/o7.mha"
expect_exit 2 "$WORK/o8.mha" "text.mha: not a MetaImage or NRRD file" -- "$S" "$WORK/text.mha" -o "$WORK/o8.mha"
expect_exit 2 "$WORK/o9.mha" "absent.mha: cannot open" -- "$S" "$WORK/absent.mha" -o "$WORK/o9.mha"
/usr/bin/python3 - "$EX/session_small.h5" "$WORK/nopose.h5" <<'PY'
import h5py, shutil, sys
shutil.copy(sys.argv[1], sys.argv[2])
with h5py.File(sys.argv[2], "a") as h: del h["streams/probe_pose"]
PY
expect_exit 2 "$WORK/o10.mha" "nopose.h5: /streams/probe_pose: missing" -- "$S" "$WORK/nopose.h5" -o "$WORK/o10.mha"
expect_exit 2 "$WORK/o11.txt" "output must end in" -- "$S" "$EX/session_small.h5" -o "$WORK/o11.txt"
expect_exit 2 "$WORK/o12.h5" "no ImageToProbe calibration" -- "$S" "$M" -o "$WORK/o12.h5"
"$S" "$M" -o "$WORK/o13.h5" --plus-config "$PLUS/PlusDeviceSet_NwirePhantomFreehand_vtkVolumeReconstructorTest2.xml" -q && pass || fail "plus -> h5 with config"
finish
