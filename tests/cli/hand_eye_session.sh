# hand-eye with the robot's poses from a session: phantom-sim hand-eye-views --session writes the
# arm's recording through the view poses (the views name their time), hand-eye --session
# interpolates it and matches the listed poses' result and the truth; the refusals (exit 2, the
# file and the view named, no output).
source "$(dirname "$0")/lib.sh"
P="$BIN/phantom-sim"
H="$BIN/hand-eye"
"$P" stereo-pair -o "$WORK/pL.png" --right "$WORK/pR.png" --rig "$WORK/rig.json" -q && pass || fail "rig"
mkdir -p "$WORK/he"
"$P" hand-eye-views --prefix "$WORK/he/t" --count 8 --session "$WORK/he/arm.h5" -o "$WORK/he/timed.json" -q && pass || fail "views with a session"
"$P" hand-eye-views --prefix "$WORK/he/l" --count 8 -o "$WORK/he/listed.json" -q && pass || fail "listed views"
/usr/bin/python3 - "$WORK/he/timed.json" "$SRC/schemas/hand-eye-views.schema.json" <<'PY' && pass || fail "timed views"
import json, sys, jsonschema
v = json.load(open(sys.argv[1]))
jsonschema.validate(v, json.load(open(sys.argv[2])))
assert all("t" in x and "gripper_to_base" not in x for x in v["views"]), v["views"][0]
assert v["session"].endswith("arm.h5")
PY
C="--calibration $WORK/rig.json --cols 9 --rows 6 --square 0.04"
"$H" "$WORK/he/timed.json" --session "$WORK/he/arm.h5" $C -o "$WORK/he/from-session.json" -q && pass || fail "hand-eye --session"
"$H" "$WORK/he/listed.json" $C -o "$WORK/he/from-list.json" -q && pass || fail "hand-eye on the list"
/usr/bin/python3 - "$WORK/he" "$SRC/schemas/hand-eye.schema.json" <<'PY' && pass || fail "session = list = truth"
import json, sys, jsonschema
s, l = (json.load(open(sys.argv[1] + "/from-%s.json" % n)) for n in ("session", "list"))
jsonschema.validate(s, json.load(open(sys.argv[2])))
p = s["poses"]
assert p["source"] == "session" and p["base_frame"] == "base" and p["gripper_frame"] == "gripper", p
assert len(p["pose_t_s"]) == 8 and l["poses"] == {"source": "views"}
d = max(abs(a - b) for ra, rb in zip(s["camera_to_gripper"], l["camera_to_gripper"]) for a, b in zip(ra, rb))
assert d < 1e-9, d
assert s["truth_error"]["translation_m"] < 1e-3 and s["truth_error"]["rotation_deg"] < 0.2, s["truth_error"]
PY
expect_exit 2 "$WORK/he/o1.json" "timed.json: view 0 (t_00.png) names a time, not a pose: give --session" -- \
  "$H" "$WORK/he/timed.json" $C -o "$WORK/he/o1.json"
expect_exit 2 "$WORK/he/o2.json" "absent.h5" -- "$H" "$WORK/he/timed.json" --session "$WORK/he/absent.h5" $C -o "$WORK/he/o2.json"
expect_exit 2 "$WORK/he/o3.json" "listed.json: view 0 (l_00.png) gives its own gripper_to_base" -- \
  "$H" "$WORK/he/listed.json" --session "$WORK/he/arm.h5" $C -o "$WORK/he/o3.json"
expect_exit 2 "$WORK/he/o4.json" "is outside the recording" -- \
  "$H" "$WORK/he/timed.json" --session "$WORK/he/arm.h5" --time-offset 100 $C -o "$WORK/he/o4.json"
expect_exit 2 "$WORK/he/o5.json" "rig.json" -- "$H" "$WORK/he/timed.json" --session "$WORK/rig.json" $C -o "$WORK/he/o5.json"
finish
