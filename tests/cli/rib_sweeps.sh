# The rib-aware sweeps end to end on the phantom's true skin with the RIBS.json fixture:
# plan-sweep under-rib (tilted and perpendicular) and soft-tissue, their figures (tilt, frames,
# clearance to the true costal margin), under-rib sweeps executed on the simulated arm with images
# and their shadowed area measured (shadow-fraction, against the phantom's shadow truth); refusals
# of bad RIBS.json files.
source "$(dirname "$0")/lib.sh"
P="$BIN/plan-sweep"
RIBS="$SRC/examples/ribs/demo-ribs.json"
REGION=--region=-0.3,0.05,-0.15,0.3,0.5,0.15
"$BIN/phantom-sim" truth -o "$WORK/truth.json" --mesh "$WORK/skin.ply" -q && pass || fail "true skin"

"$P" under-rib "$WORK/skin.ply" "$RIBS" $REGION -o "$WORK/under.json" --preview "$WORK/under.png" -q && pass || fail "under-rib"
"$P" under-rib "$WORK/skin.ply" "$RIBS" $REGION --tilt-deg 0 -o "$WORK/perp.json" -q && pass || fail "perpendicular"
"$P" soft-tissue "$WORK/skin.ply" "$RIBS" $REGION --bands surface --width 0.035 -o "$WORK/soft.json" \
  --preview "$WORK/soft.png" -q 2>"$WORK/soft.err" && pass || fail "soft-tissue: $(cat "$WORK/soft.err")"
file "$WORK/under.png" "$WORK/soft.png" | grep -c PNG | grep -q 2 && pass || fail "previews"
/usr/bin/python3 - "$WORK/under.json" "$WORK/perp.json" "$WORK/soft.json" "$WORK/truth.json" <<'PY' && pass || fail "path figures"
import json, math, sys
import numpy as np
under, perp, soft, truth = (json.load(open(f)) for f in sys.argv[1:5])
def frame(q):
    w, x, y, z = q
    return np.array([[1-2*(y*y+z*z), 2*(x*y-w*z), 2*(x*z+w*y)], [2*(x*y+w*z), 1-2*(x*x+z*z), 2*(y*z-w*x)],
                     [2*(x*z-w*y), 2*(y*z+w*x), 1-2*(x*x+y*y)]])
for p, speed, force in ((under, 0.01, 15.0), (perp, 0.01, 15.0), (soft, 0.01, 15.0)):
    assert p["format"] == "robus-path" and len(p["legs"]) >= 2, p["legs"]
    w = p["waypoints"]
    assert all(x["force_N"] == force for x in w)
    assert abs(p["duration_s"] - p["length_m"] / speed) < 1e-6
    assert all(w[i + 1]["t_s"] > w[i]["t_s"] for i in range(len(w) - 1))
    for x in w:
        R = frame(x["orientation_wxyz"])
        assert abs(R[:, 1] @ R[:, 2]) < 1e-9 and np.allclose(np.cross(R[:, 1], R[:, 2]), R[:, 0], atol=1e-9)
# Under-rib: same places as the perpendicular sweep, n 30 deg from its n (the surface normal), about t,
# the beam leaning toward the head.
assert under["rib_sweep"]["kind"] == "under-rib" and len(under["rib_sweep"]["boundary_points_m"]) == 4
assert abs(under["rib_sweep"]["tilt_measured_deg"][0] - 30) < 1e-6 and abs(under["rib_sweep"]["tilt_measured_deg"][1] - 30) < 1e-6
lean = []
for a, b in zip(under["waypoints"], perp["waypoints"]):
    assert a["position_m"] == b["position_m"]
    Ra, Rb = frame(a["orientation_wxyz"]), frame(b["orientation_wxyz"])
    ang = math.degrees(math.acos(min(1.0, Ra[:, 2] @ Rb[:, 2])))
    assert abs(ang - 30.0) < 1e-4, ang
    assert Ra[:, 0] @ Rb[:, 0] > 1 - 1e-9          # the rotation is about t
    lean.append(-Ra[2, 2] + Rb[2, 2])              # beam z (toward the head) minus the perpendicular one's
assert np.mean(lean) > 0.25, np.mean(lean)
# Soft tissue: every waypoint caudal of the true costal margin (truth polylines, x inside their range).
pts = np.vstack([np.array(truth["rib_boundary"]["left"])[::-1], truth["rib_boundary"]["right"]])
o = np.argsort(pts[:, 0]); xs, zs = pts[o, 0], pts[o, 2]
inside = [x["position_m"] for x in soft["waypoints"] if xs[0] <= x["position_m"][0] <= xs[-1]
          and x["position_m"][2] > np.interp(x["position_m"][0], xs, zs)]
assert not inside, inside[:3]
c = soft["rib_sweep"]["clearance"]
assert c["waypoints_inside"] == 0 and c["min_face_m"] > 0, c
assert soft["rib_sweep"]["kept_lateral_length_m"] < 0.8 * soft["rib_sweep"]["full_lateral_length_m"]
PY

# Figure 3: distance of the soft-tissue sweep (waypoints and probe faces) to the true boundary.
"$BIN/rib-clearance" "$WORK/soft.json" --truth "$WORK/truth.json" -o "$WORK/clear.json" -q && pass || fail "rib-clearance"
/usr/bin/python3 -c "
import json; c=json.load(open('$WORK/clear.json'))
assert c['waypoints_inside'] == 0 and c['faces_inside'] == 0, c
assert c['min_waypoint_m'] > 0.01 and c['min_face_m'] > 0.003 and c['mean_waypoint_m'] > 0.04, c" \
  && pass || fail "soft-tissue clearance: $(cat "$WORK/clear.json")"

# Figure 2 in small: the tilted and the perpendicular sweep 30 mm caudal of the boundary (where the
# -30 deg beam passes beneath this phantom's rib layer; through the boundary points themselves the
# force ramp of the tilted sweep trips the 35 N stop on the simulated arm, see docs/rib-sweeps.md)
# on the arm with 2 images/s, the shadowed area measured from the images and against the truth.
echo '{"sim": {"image_rate_hz": 2.0}}' > "$WORK/config.json"
for s in under perp; do
  tilt=-30; [ $s = perp ] && tilt=0
  "$P" under-rib "$WORK/skin.ply" "$RIBS" $REGION --tilt-deg $tilt --offset 0.03 -o "$WORK/$s-30mm.json" -q \
    && pass || fail "plan $s 30 mm caudal"
  "$BIN/execute-scan" "$WORK/$s-30mm.json" -o "$WORK/scan-$s.h5" --config "$WORK/config.json" --summary "$WORK/scan-$s.json" \
    --record-rate 50 -q && pass || fail "execute $s"
  "$BIN/shadow-fraction" "$WORK/scan-$s.h5" --truth -o "$WORK/shadow-$s.json" -q && pass || fail "shadow-fraction $s"
done
/usr/bin/python3 - "$WORK/shadow-under.json" "$WORK/shadow-perp.json" "$WORK/scan-under.json" <<'PY' && pass || fail "shadow figures"
import json, sys
u, p, s = (json.load(open(f)) for f in sys.argv[1:4])
assert s["completed"] and s["peak_force_N"] < 25, s
for r in (u, p):
    assert r["frames_used"] > 20 and r["truth"]["dice"] > 0.75, r["truth"]
    assert abs(r["shadow_fraction"] - r["truth"]["shadow_fraction"]) < 0.05, r
print("30 mm caudal: under-rib %.3f (truth %.3f), perpendicular %.3f (truth %.3f)" % (
    u["shadow_fraction"], u["truth"]["shadow_fraction"], p["shadow_fraction"], p["truth"]["shadow_fraction"]))
assert u["shadow_fraction"] < p["shadow_fraction"] and u["truth"]["shadow_fraction"] < p["truth"]["shadow_fraction"]
PY

# Bad RIBS.json: exit 2, the file named, no output.
/usr/bin/python3 - "$RIBS" "$WORK" <<'PY'
import json, sys
d = json.load(open(sys.argv[1])); w = sys.argv[2]
b = dict(d); del b["boundary"]; json.dump(b, open(w + "/nokey.json", "w"))
b = json.loads(json.dumps(d)); b["boundary"] = {"left": [], "right": [d["boundary"]["right"][0]], "start_m": None}
json.dump(b, open(w + "/one.json", "w"))
t = json.dumps(d); i = t.index('"right": [[') + 11
open(w + "/inf.json", "w").write(t[:i] + "1e999" + t[t.index(",", i):])
b = json.loads(json.dumps(d)); b["boundary"]["left"][0][0] = float("nan"); json.dump(b, open(w + "/nan.json", "w"))
b = json.loads(json.dumps(d)); b["lateral_centres"] = []; json.dump(b, open(w + "/nocentre.json", "w"))
open(w + "/trunc.json", "w").write(json.dumps(d)[:300])
PY
O="$WORK/never.json"
expect_exit 2 "$O" "nokey.json" -- "$P" under-rib "$WORK/skin.ply" "$WORK/nokey.json" -o "$O"
expect_exit 2 "$O" "nokey.json" -- "$P" soft-tissue "$WORK/skin.ply" "$WORK/nokey.json" -o "$O"
expect_exit 2 "$O" "one.json: the rib boundary has 1 point(s)" -- "$P" under-rib "$WORK/skin.ply" "$WORK/one.json" -o "$O"
expect_exit 2 "$O" "inf.json" -- "$P" soft-tissue "$WORK/skin.ply" "$WORK/inf.json" -o "$O"
expect_exit 2 "$O" "nan.json" -- "$P" under-rib "$WORK/skin.ply" "$WORK/nan.json" -o "$O"
expect_exit 2 "$O" "nocentre.json: lateral_centres is empty" -- "$P" under-rib "$WORK/skin.ply" "$WORK/nocentre.json" -o "$O"
expect_exit 2 "$O" "trunc.json" -- "$P" under-rib "$WORK/skin.ply" "$WORK/trunc.json" -o "$O"
expect_exit 2 "$O" "missing.json" -- "$P" under-rib "$WORK/skin.ply" "$WORK/missing.json" -o "$O"
expect_exit 2 "$O" "--truth" -- "$BIN/rib-clearance" "$WORK/soft.json" -o "$O"
expect_exit 2 "$O" "nan.json" -- "$BIN/rib-clearance" "$WORK/soft.json" --ribs "$WORK/nan.json" -o "$O"
expect_exit 2 "$O" "truth.json" -- "$BIN/shadow-fraction" "$WORK/truth.json" -o "$O"
finish
