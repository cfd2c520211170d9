# compare-sessions end to end on two small phantom-sim exams (seeds 1 and 2, 5x fast, 64 x 64
# images): the JSON's figures checked independently (poses re-interpolated from the files, the
# closest pair searched by brute force, Hamming distances from the dHashes, the reductions),
# the figure, self-comparison, t= / frame= views; refusals of bad input without output.
source "$(dirname "$0")/lib.sh"
C="$BIN/compare-sessions"
PY=/usr/bin/python3
SIM="$BIN/phantom-sim freehand --time-scale 0.2 --image-width 64 --image-height 64 -q"
$SIM -o "$WORK/f1.h5" && pass || fail "exam seed 1"
$BIN/phantom-sim freehand --time-scale 0.2 --image-width 64 --image-height 64 -q -o "$WORK/f2.h5" --seed 2 && pass || fail "exam seed 2"

"$C" "$WORK/f1.h5" "$WORK/f2.h5" --at "pancreas transverse" --at "liver sagittal" -o "$WORK/c.json" \
  --figure "$WORK/c.png" 2>"$WORK/c.log" && pass || fail "run: $(cat "$WORK/c.log")"
grep -q "pancreas transverse: frame .* reduction .* (paper 72.7 %)" "$WORK/c.log" && pass || fail "summary line: $(cat "$WORK/c.log")"
file "$WORK/c.png" | grep -q "PNG image" && pass || fail "figure is a PNG"

$PY - "$WORK/c.json" "$WORK/f1.h5" "$WORK/f2.h5" <<'PY' && pass || fail "figures"
import json, sys
import h5py, numpy as np
r = json.load(open(sys.argv[1]))
RHO, FMIN = r["metric"]["rotation_scale_m"], r["metric"]["contact_force_N"]
assert RHO == 0.05 and FMIN == 2.0, r["metric"]

def qmul(a, b):
    w1, x1, y1, z1 = a; w2, x2, y2, z2 = b
    return np.array([w1*w2 - x1*x2 - y1*y2 - z1*z2, w1*x2 + x1*w2 + y1*z2 - z1*y2,
                     w1*y2 - x1*z2 + y1*w2 + z1*x2, w1*z2 + x1*y2 - y1*x2 + z1*w2])
def qrot(q, v):
    return qmul(qmul(q, np.r_[0.0, v]), q * np.array([1, -1, -1, -1]))[1:]
def slerp(a, b, t):
    if np.dot(a, b) < 0: b = -b
    d = min(1.0, np.dot(a, b)); th = np.arccos(d)
    if th < 1e-12: return a
    return (np.sin((1 - t) * th) * a + np.sin(t * th) * b) / np.sin(th)
def mat2q(m):
    w = np.sqrt(max(0.0, 1 + m[0,0] + m[1,1] + m[2,2])) / 2
    return np.array([w, (m[2,1] - m[1,2]) / (4*w), (m[0,2] - m[2,0]) / (4*w), (m[1,0] - m[0,1]) / (4*w)])

def frame_poses(path):
    f = h5py.File(path)
    u, p, w = f["streams/ultrasound"], f["streams/probe_pose"], f["streams/wrench"]
    ft, pt = u["t"][:], p["t"][:]
    pos, ori, st = p["position"][:], p["orientation"][:], p["status"][:]
    cal = np.array(u.attrs["image_to_probe"]).reshape(4, 4)
    sx, sy = u.attrs["pixel_spacing_m"]
    H, W = u["frames"].shape[1:]
    c = (cal @ np.array([(W - 1) / 2 * sx, (H - 1) / 2 * sy, 0, 1]))[:3]
    qc = mat2q(cal[:3, :3])
    wt, F = w["t"][:], np.linalg.norm(w["force"][:], axis=1)
    out = []
    for i, t in enumerate(ft):
        k = np.searchsorted(pt, t, side="right")
        if t < pt[0] or t > pt[-1]: out.append(None); continue
        if k == len(pt) or pt[k - 1] == t:
            a = 0.0; k0 = k1 = k - 1
        else:
            k0, k1 = k - 1, k; a = (t - pt[k0]) / (pt[k1] - pt[k0])
        if not (st[k0] and st[k1]) or t - pt[k0] > 0.5 or pt[k1] - t > 0.5: out.append(None); continue
        q = slerp(ori[k0], ori[k1], a); q /= np.linalg.norm(q)
        x = (1 - a) * pos[k0] + a * pos[k1] + qrot(q, c)
        force = np.interp(t, wt, F) if wt[0] <= t <= wt[-1] else 0.0
        out.append((x, qmul(q, qc), force > FMIN, t))
    ann = [(s, e, o.decode(), pl.decode()) for s, e, o, pl in zip(f["annotations/t_start"][:], f["annotations/t_end"][:],
                                                                 f["annotations/organ"][:], f["annotations/plane"][:])]
    return out, ann

def dist(a, b):
    dp = np.linalg.norm(a[0] - b[0])
    rel = qmul(a[1] * np.array([1, -1, -1, -1]), b[1])
    th = 2 * np.arctan2(np.linalg.norm(rel[1:]), abs(rel[0]))
    return dp, th, np.hypot(dp, RHO * th)

first, ann = frame_poses(sys.argv[2])
second, _ = frame_poses(sys.argv[3])
cand2 = [j for j, s in enumerate(second) if s is not None and s[2]]
assert r["frames"]["second_candidates"] == len(cand2), (r["frames"], len(cand2))
S = np.array([second[j][0] for j in cand2])
for v, organ, plane in zip(r["views"], ["pancreas", "liver"], ["transverse", "sagittal"]):
    assert v["organ"] == organ and v["plane"] == plane, v
    spans = [(s, e) for s, e, o, pl in ann if o == organ and pl == plane]
    i, j = v["first"]["frame"], v["second"]["frame"]
    assert any(s <= first[i][3] <= e for s, e in spans), (i, spans)
    assert first[i][2] and second[j][2], "candidates are in contact"
    assert np.allclose(v["first"]["position_m"], first[i][0], atol=1e-9), (v["first"], first[i])
    assert np.allclose(v["second"]["position_m"], second[j][0], atol=1e-9)
    dp, th, d = dist(first[i], second[j])
    pd = v["pose_distance"]
    assert abs(pd["position_m"] - dp) < 1e-9 and abs(pd["angle_deg"] - np.degrees(th)) < 1e-6 and abs(pd["metric_m"] - d) < 1e-9, (pd, dp, th, d)
    # Brute force: no pair of the view is closer.
    best = min(dist(first[a], second[b])[2] for a in range(len(first)) if first[a] is not None and first[a][2]
               and any(s <= first[a][3] <= e for s, e in spans) for b in cand2)
    assert abs(best - d) < 1e-9, (best, d)
    assert d < 0.01, "the second exam passes within 1 cm of the first"

h = r["hamming"]; hashes = [int(e["dhash"], 16) for e in r["images"]]
assert [e["id"] for e in r["images"]] == ["F1", "F2", "S1", "S2"]
for a in range(4):
    for b in range(4):
        assert h[a][b] == bin(hashes[a] ^ hashes[b]).count("1")
nb = r["normalization"]["bits"]
assert nb == h[0][1] and r["normalization"]["images"] == ["F1", "F2"]
assert all(abs(r["normalized"][a][b] - h[a][b] / nb) < 1e-12 for a in range(4) for b in range(4))
assert r["normalized"][0][1] == 1.0 and r["normalized"][0][0] == 0.0
for k, (red, paper) in enumerate(zip(r["reductions"], [72.7, 66.7])):
    m, o = h[k][2 + k], h[k][3 - k]
    assert red["matching"] == {"image": "S%d" % (k + 1), "bits": m, "normalized": m / nb}, red
    assert red["opposite"]["image"] == "S%d" % (2 - k) and red["opposite"]["bits"] == o
    assert abs(red["reduction_pct"] - 100.0 * (o - m) / o) < 1e-9 and red["paper_pct"] == paper
    assert red["matching_closer"] == (m < o)
assert r["provenance"]["tool"] == "compare-sessions" and r["inputs"]["second"].endswith("f2.h5")
PY

# A session against itself: every view finds its own frame at d = 0, the matching image is identical.
"$C" "$WORK/f1.h5" "$WORK/f1.h5" --at "pancreas transverse" --at "liver sagittal" -o - -q > "$WORK/self.json" && pass || fail "self run"
$PY - "$WORK/self.json" <<'PY' && pass || fail "self figures"
import json, sys
r = json.load(open(sys.argv[1]))
for v, red in zip(r["views"], r["reductions"]):
    assert v["first"]["frame"] == v["second"]["frame"] and v["pose_distance"]["metric_m"] == 0.0, v
    assert red["matching"]["bits"] == 0 and red["reduction_pct"] == 100.0, red
PY

# t= and frame= views (a time between frames goes to the nearest frame); three views.
"$C" "$WORK/f1.h5" "$WORK/f2.h5" --at frame=40 --at t=30.02 --at "liver sagittal" --rotation-scale 0.1 -o - -q > "$WORK/tf.json" && pass || fail "t/frame run"
$PY - "$WORK/tf.json" "$WORK/f1.h5" <<'PY' && pass || fail "t/frame figures"
import json, sys, h5py, numpy as np
r = json.load(open(sys.argv[1]))
t = h5py.File(sys.argv[2])["streams/ultrasound/t"][:]
assert r["views"][0]["first"]["frame"] == 40 and r["views"][0]["kind"] == "frame"
assert r["views"][1]["first"]["frame"] == int(np.argmin(np.abs(t - 30.02))) and r["views"][1]["kind"] == "time"
assert r["metric"]["rotation_scale_m"] == 0.1 and len(r["images"]) == 6 and len(r["normalized"]) == 6
assert r["reductions"][0]["paper_pct"] is None and r["reductions"][2]["paper_pct"] == 66.7
for k, red in enumerate(r["reductions"]):   # n > 2: the nearest non-matching S image
    row = r["hamming"][k]
    assert red["opposite"]["bits"] == min(row[3 + j] for j in range(3) if j != k), red
PY

# Options before the positionals: --at and --normalize-by take only their own values.
"$C" --at "pancreas transverse" --at "liver sagittal" --normalize-by F1 F2 "$WORK/f1.h5" "$WORK/f2.h5" -o - -q > "$WORK/first.json" \
  && $PY -c "import json, sys; a, b = json.load(open(sys.argv[1])), json.load(open(sys.argv[2])); assert a['hamming'] == b['hamming'] and a['views'] == b['views']" "$WORK/c.json" "$WORK/first.json" \
  && pass || fail "options first"

# Bad input: exit 2, the message names the file and the problem, no output (JSON nor figure).
$BIN/phantom-sim freehand --time-scale 0.05 --no-images -q -o "$WORK/noimg.h5" && pass || fail "exam without images"
cp "$WORK/f2.h5" "$WORK/nopose.h5"
$PY -c "import h5py, sys; f = h5py.File(sys.argv[1], 'a'); del f['streams/probe_pose']" "$WORK/nopose.h5" && pass || fail "strip pose"
echo "garbage" > "$WORK/bad.h5"
A=(--at "pancreas transverse" --at "liver sagittal")
O="$WORK/out/o.json"
mkdir -p "$WORK/out"
expect_exit 2 "$O" "f1.h5: no annotation with organ 'spleen' and plane 'sagittal'" -- "$C" "$WORK/f1.h5" "$WORK/f2.h5" --at "spleen sagittal" --at "liver sagittal" -o "$O" --figure "$WORK/out/o.png"
expect_exit 2 "$O" "'right_kidney sagittal'" -- "$C" "$WORK/f1.h5" "$WORK/f2.h5" --at "spleen sagittal" --at "liver sagittal" -o "$O" --figure "$WORK/out/o.png"
expect_exit 2 "$O" "frame 100000 requested, the session has" -- "$C" "$WORK/f1.h5" "$WORK/f2.h5" --at frame=100000 --at "liver sagittal" -o "$O" --figure "$WORK/out/o.png"
expect_exit 2 "$O" "at least 2" -- "$C" "$WORK/f1.h5" "$WORK/f2.h5" --at "liver sagittal" -o "$O" --figure "$WORK/out/o.png"
expect_exit 2 "$O" "cannot normalise by a distance of 0 bits" -- "$C" "$WORK/f1.h5" "$WORK/f2.h5" --at frame=40 --at frame=40 -o "$O" --figure "$WORK/out/o.png"
expect_exit 2 "$O" "noimg.h5: /streams/ultrasound: missing" -- "$C" "$WORK/f1.h5" "$WORK/noimg.h5" "${A[@]}" -o "$O" --figure "$WORK/out/o.png"
expect_exit 2 "$O" "nopose.h5: /streams/probe_pose: missing" -- "$C" "$WORK/nopose.h5" "$WORK/f1.h5" "${A[@]}" -o "$O" --figure "$WORK/out/o.png"
expect_exit 2 "$O" "bad.h5: not an HDF5 file" -- "$C" "$WORK/f1.h5" "$WORK/bad.h5" "${A[@]}" -o "$O" --figure "$WORK/out/o.png"
expect_exit 2 "$O" "expected 'ORGAN PLANE'" -- "$C" "$WORK/f1.h5" "$WORK/f2.h5" --at pancreas --at "liver sagittal" -o "$O" --figure "$WORK/out/o.png"
expect_exit 2 "$O" "--figure must be a .png" -- "$C" "$WORK/f1.h5" "$WORK/f2.h5" "${A[@]}" -o "$O" --figure "$WORK/out/o.jpg"
expect_exit 2 "$O" "expected an image F1..F2 or S1..S2" -- "$C" "$WORK/f1.h5" "$WORK/f2.h5" "${A[@]}" --normalize-by F1 S3 -o "$O"
[ -z "$(ls -A "$WORK/out")" ] && pass || fail "output left behind: $(ls -A "$WORK/out")"
# An existing output is kept without --force.
echo keep > "$O"
expect_exit 2 "" "exists" -- "$C" "$WORK/f1.h5" "$WORK/f2.h5" "${A[@]}" -o "$O"
[ "$(cat "$O")" = keep ] && pass || fail "existing output overwritten"
"$C" "$WORK/f1.h5" "$WORK/f2.h5" "${A[@]}" --normalize-by S1 S2 -o "$O" --force -q && pass || fail "--force"
$PY -c "import json, sys; r = json.load(open(sys.argv[1])); assert r['normalization']['images'] == ['S1', 'S2'] and r['normalized'][2][3] == 1.0" "$O" && pass || fail "--normalize-by S1 S2"
finish
