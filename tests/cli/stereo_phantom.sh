# The digital phantom's stereo rig end to end: boards -> stereo-calibrate against the rig's truth,
# its rendered pair -> stereo-cloud -> error against the true skin, hand-eye from board views at
# robot poses (both setups) against the truth, and the cloud put into another frame.
source "$(dirname "$0")/lib.sh"
C="$BIN/stereo-calibrate"
S="$BIN/stereo-cloud"
cat > "$WORK/readpcd.py" <<'PY'
import sys, numpy as np
def read(path):
    b = open(path, "rb").read()
    i = b.index(b"DATA binary\n") + len(b"DATA binary\n")
    h = dict((l.split(" ", 1) + [""])[:2] for l in b[:i].decode().splitlines() if not l.startswith("#"))
    pts = np.frombuffer(b[i:], dtype=np.float32).reshape(-1, 4)
    return h, pts
PY

P="$BIN/phantom-sim"
mkdir -p "$WORK/boards"
"$P" stereo-boards --prefix "$WORK/boards/b" --count 10 -o "$WORK/boards.json" -q && pass || fail "stereo-boards"
"$C" --cols 9 --rows 6 --square 0.04 --left "$WORK"/boards/b_left_*.png --right "$WORK"/boards/b_right_*.png \
  -o "$WORK/sim_calib.json" -q && pass || fail "calibrate the rendered boards"
/usr/bin/python3 - "$WORK/sim_calib.json" "$WORK/boards.json" "$SRC/schemas/stereo-rig.schema.json" <<'PY' && pass || fail "calibration against the rig's truth"
import json, sys, math, jsonschema
e, t = json.load(open(sys.argv[1])), json.load(open(sys.argv[2]))
jsonschema.validate(t, json.load(open(sys.argv[3])))
assert len(t["boards"]) == 10 and e["pairs_used"] == 10, e["pairs_used"]
assert e["rms_reprojection_px"] < 0.2, e["rms_reprojection_px"]
assert abs(e["baseline_m"] - t["baseline_m"]) < 0.5e-3, (e["baseline_m"], t["baseline_m"])
assert abs(e["left"]["camera_matrix"][0][0] - t["left"]["camera_matrix"][0][0]) < 2.0
R = e["R"]; ang = math.degrees(math.acos(min(1.0, (R[0][0] + R[1][1] + R[2][2] - 1) / 2)))
assert ang < 0.1, ang
PY
"$P" stereo-pair -o "$WORK/pL.png" --right "$WORK/pR.png" --rig "$WORK/rig.json" -q && pass || fail "stereo-pair"
"$S" "$WORK/pL.png" "$WORK/pR.png" --calibration "$WORK/sim_calib.json" -o "$WORK/phantom.pcd" --dense -q \
  && pass || fail "cloud of the phantom pair"
"$P" stereo-error "$WORK/phantom.pcd" --rig "$WORK/rig.json" -o "$WORK/err.json" -q && pass || fail "stereo-error"
/usr/bin/python3 - "$WORK/err.json" <<'PY' && pass || fail "cloud error against the true skin"
import json, sys
e = json.load(open(sys.argv[1]))
assert e["on_skin"] > 30000, e["on_skin"]
assert e["mean_abs_error_m"] < 3e-3 and e["p95_abs_error_m"] < 5e-3, e
# No range bias beyond half a millimetre; the gross mismatches stay a few percent.
assert abs(e["median_signed_error_m"]) < 0.5e-3 and e["gross_error_fraction"] < 0.04, e
PY
expect_exit 2 "$WORK/e1.json" "pL.png: unknown point-cloud format" -- "$P" stereo-error "$WORK/pL.png" --rig "$WORK/rig.json" -o "$WORK/e1.json"
expect_exit 2 "$WORK/e2.json" "sim_calib.json: does not match schema" -- "$P" stereo-error "$WORK/phantom.pcd" --rig "$WORK/sim_calib.json" -o "$WORK/e2.json"
# The camera registered to the robot: hand-eye from rendered board views at robot poses, both
# setups, against the truth; the cloud put into another frame.
H="$BIN/hand-eye"
mkdir -p "$WORK/he"
# The eye-to-hand board is the flange's A4 sheet (25 mm squares): the rig's camera sees it 0.25..0.45 m away.
for setup in eye-in-hand eye-to-hand; do
  sq=0.04; [ $setup = eye-to-hand ] && sq=0.025
  "$P" hand-eye-views --setup $setup --prefix "$WORK/he/$setup" --count 8 --square $sq -o "$WORK/he/$setup.json" -q && pass || fail "views $setup"
  "$H" "$WORK/he/$setup.json" --setup $setup --calibration "$WORK/sim_calib.json" --cols 9 --rows 6 --square $sq \
    -o "$WORK/he/$setup-result.json" -q && pass || fail "hand-eye $setup"
  /usr/bin/python3 - "$WORK/he/$setup-result.json" "$SRC/schemas/hand-eye.schema.json" $setup <<'PY' && pass || fail "hand-eye $setup figures"
import json, sys, jsonschema
r = json.load(open(sys.argv[1]))
jsonschema.validate(r, json.load(open(sys.argv[2])))
assert r["setup"] == sys.argv[3] and r["views_used"] == 8, r["views_used"]
assert r["truth_error"]["translation_m"] < 2e-3 and r["truth_error"]["rotation_deg"] < 0.3, r["truth_error"]
assert r["residual_translation_m"]["rms"] < 2e-3 and r["reprojection_px"]["rms"] < 0.5, r
PY
done
# The eye-to-hand views' camera is the stereo-pair rig's left camera (same pose, intrinsics, distortion), placed
# by the bench's phantom placement; the flange poses are the Panda's (joint angles inside its limits).
/usr/bin/python3 - "$WORK/he/eye-to-hand.json" "$WORK/rig.json" "$SRC/schemas/hand-eye-views.schema.json" <<'PY' && pass || fail "eye-to-hand views of the rig"
import json, sys, jsonschema, numpy as np
v, rig = json.load(open(sys.argv[1])), json.load(open(sys.argv[2]))
jsonschema.validate(v, json.load(open(sys.argv[3])))
t = v["truth"]
L = np.array(rig["left_camera_to_phantom"]); B = np.array(t["rig"]["phantom_to_base"])
assert np.abs(np.array(t["rig"]["left_camera_to_phantom"]) - L).max() < 1e-12
assert np.abs(np.array(t["camera_to_base"]) - B @ L).max() < 1e-9
assert t["rig"]["image_size"] == rig["image_size"] and abs(t["rig"]["focal_px"] - rig["left"]["camera_matrix"][0][0]) < 1e-9
assert t["rig"]["distortion"] == rig["left"]["distortion"]
lo = np.array([-2.8973, -1.7628, -2.8973, -3.0718, -2.8973, -0.0175, -2.8973]) + 0.1
hi = np.array([2.8973, 1.7628, 2.8973, -0.0698, 2.8973, 3.7525, 2.8973]) - 0.1
for view in v["views"]:
    q = np.array(view["joints_rad"]); g = np.array(view["gripper_to_base"])
    assert (q >= lo - 1e-9).all() and (q <= hi + 1e-9).all(), q
    assert np.linalg.norm(g[:3, 3] - [0, 0, 0.333]) < 0.855, g[:3, 3]   # the Panda's reach from its shoulder
    assert (np.linalg.inv(B) @ g)[1, 3] > 0.165 + 0.03                    # the flange clear of the phantom
PY
# The registration: hand-eye's camera_to_base through the placement into the phantom frame, against the rig's truth.
R="$BIN/register-camera"
"$R" "$WORK/he/eye-to-hand-result.json" --truth "$WORK/rig.json" -o "$WORK/he/registration.json" -q && pass || fail "register-camera"
/usr/bin/python3 - "$WORK/he/registration.json" "$SRC/schemas/camera-registration.schema.json" <<'PY' && pass || fail "registration figures"
import json, sys, jsonschema
r = json.load(open(sys.argv[1]))
jsonschema.validate(r, json.load(open(sys.argv[2])))
e = r["truth_error"]
assert e["translation_m"] < 0.5e-3 and e["rotation_deg"] < 0.1 and e["point_m"] < 1.5e-3, e
assert "camera_to_base" not in r   # stereo-cloud --transform would take it for the base frame
PY
"$S" "$WORK/pL.png" "$WORK/pR.png" --calibration "$WORK/sim_calib.json" --transform "$WORK/he/registration.json" \
  -o "$WORK/registered.pcd" -q && pass || fail "the cloud through the registration"
/usr/bin/python3 - "$WORK" <<'PY' && pass || fail "the registered cloud against the rig's truth"
import sys, numpy as np; sys.path.insert(0, sys.argv[1]); from readpcd import read
h, p = read(sys.argv[1] + "/registered.pcd")
vp = [float(x) for x in h["VIEWPOINT"].split()[:3]]
assert np.linalg.norm(np.array(vp) - [0, 0.62, -0.3]) < 1e-3, vp
PY
# A placement of the scan configuration reaches the views and the registration alike.
"$P" hand-eye-views --setup eye-to-hand --config "$SRC/examples/scan-config-side.json" --prefix "$WORK/he/side" --count 6 \
  --square 0.025 -o "$WORK/he/side.json" -q && pass || fail "eye-to-hand views, another placement"
"$H" "$WORK/he/side.json" --setup eye-to-hand --calibration "$WORK/sim_calib.json" --cols 9 --rows 6 --square 0.025 \
  -o "$WORK/he/side-result.json" -q && pass || fail "hand-eye, another placement"
"$R" "$WORK/he/side-result.json" --config "$SRC/examples/scan-config-side.json" --truth "$WORK/rig.json" \
  -o "$WORK/he/side-registration.json" -q && pass || fail "register-camera, another placement"
"$R" "$WORK/he/side-result.json" --truth "$WORK/rig.json" -o "$WORK/he/wrong-registration.json" -q && pass || fail "register-camera, wrong placement"
/usr/bin/python3 - "$WORK/he/side-registration.json" "$WORK/he/wrong-registration.json" <<'PY' && pass || fail "the placement matters"
import json, sys
ok, wrong = (json.load(open(p))["truth_error"] for p in sys.argv[1:3])
assert ok["translation_m"] < 0.5e-3 and ok["rotation_deg"] < 0.1, ok
assert wrong["rotation_deg"] > 45, wrong
PY
expect_exit 2 "$WORK/he/r1.json" "not an eye-to-hand result" -- "$R" "$WORK/he/eye-in-hand-result.json" -o "$WORK/he/r1.json"
expect_exit 2 "$WORK/he/r2.json" "eye-to-hand.json: does not match schema" -- "$R" "$WORK/he/eye-to-hand.json" -o "$WORK/he/r2.json"
expect_exit 2 "$WORK/he/r3.json" "has no left_camera_to_phantom" -- "$R" "$WORK/he/eye-to-hand-result.json" --truth "$WORK/sim_calib.json" -o "$WORK/he/r3.json"
expect_exit 2 "$WORK/he/o1.json" "--setup" -- "$H" "$WORK/he/eye-in-hand.json" --setup both --calibration "$WORK/sim_calib.json" \
  --cols 9 --rows 6 --square 0.04 -o "$WORK/he/o1.json"
expect_exit 2 "$WORK/he/o2.json" "boards.json: does not match schema" -- "$H" "$WORK/boards.json" --calibration "$WORK/sim_calib.json" \
  --cols 9 --rows 6 --square 0.04 -o "$WORK/he/o2.json"
# A transform with a scaled rotation is refused; the phantom rig's own pose puts the cloud in the phantom frame.
printf '{"camera_to_frame": [[2,0,0,0],[0,1,0,0],[0,0,1,0],[0,0,0,1]]}' > "$WORK/scaled.json"
expect_exit 2 "$WORK/t1.pcd" "scaled.json: camera_to_frame: not a rigid transform" -- \
  "$S" "$WORK/pL.png" "$WORK/pR.png" --calibration "$WORK/rig.json" --transform "$WORK/scaled.json" -o "$WORK/t1.pcd"
expect_exit 2 "$WORK/t2.pcd" "needs the arm's pose at capture" -- \
  "$S" "$WORK/pL.png" "$WORK/pR.png" --calibration "$WORK/rig.json" --transform "$WORK/he/eye-in-hand-result.json" -o "$WORK/t2.pcd"
/usr/bin/python3 -c "
import json, sys; r = json.load(open(sys.argv[1])); json.dump({'camera_to_frame': r['left_camera_to_phantom']}, open(sys.argv[2], 'w'))" \
  "$WORK/rig.json" "$WORK/cam2phantom.json"
"$S" "$WORK/pL.png" "$WORK/pR.png" --calibration "$WORK/rig.json" --transform "$WORK/cam2phantom.json" -o "$WORK/inphantom.pcd" -q \
  && pass || fail "cloud in the phantom frame"
"$S" "$WORK/pL.png" "$WORK/pR.png" --calibration "$WORK/rig.json" --transform "$WORK/rig.json" -o "$WORK/inphantom2.pcd" -q \
  && cmp -s <(tail -c 4915200 "$WORK/inphantom.pcd") <(tail -c 4915200 "$WORK/inphantom2.pcd") && pass || fail "--transform RIG.json"
/usr/bin/python3 - "$WORK" <<'PY' && pass || fail "cloud in the phantom frame: figures"
import sys, numpy as np; sys.path.insert(0, sys.argv[1]); from readpcd import read
h, p = read(sys.argv[1] + "/inphantom.pcd")
assert h["VIEWPOINT"].split()[:3] == ["0", "0.62", "-0.3"], h["VIEWPOINT"]
z = p[:, :3].reshape(480, 640, 3)
# The image centre looks at the phantom's belly (phantom frame: y up from the table, 0.05..0.2 m there).
c = z[220:260, 300:340].reshape(-1, 3); c = c[np.isfinite(c[:, 0])]
assert len(c) > 500 and 0.05 < np.median(c[:, 1]) < 0.22 and abs(np.median(c[:, 0])) < 0.05, np.median(c, axis=0)
PY
finish
