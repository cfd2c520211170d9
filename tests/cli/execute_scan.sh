# execute-scan on the simulated arm: a planned stretch end to end (session + summary), the
# safety stop on a frozen F/T (exit 3, session kept), and every refusal before the arm moves.
source "$(dirname "$0")/lib.sh"
E="$BIN/execute-scan"
EX="$SRC/examples"
PATH_JSON="$EX/paths/transverse-excerpt.json"
URDF="$EX/robots/panda_arm.urdf"

"$E" "$PATH_JSON" -o "$WORK/scan.h5" --summary "$WORK/s.json" --record-rate 200 -q && pass || fail "planned run"
/usr/bin/python3 - "$WORK/s.json" "$WORK/scan.h5" <<'PY' && pass || fail "summary and session figures"
import json, sys, h5py
s = json.load(open(sys.argv[1]))
assert s["completed"] and not s["safety_stop"], s
for k in ("position_error_mean_m", "position_error_p95_m", "orientation_error_mean_deg", "orientation_error_p95_deg",
          "force_error_mean_N", "force_error_p95_N"):
    assert len(s[k]) == 3, k
assert max(s["position_error_mean_m"]) < 2e-3 and max(s["force_error_mean_N"]) < 0.5, s
assert max(s["orientation_error_mean_deg"]) < 1.0 and s["peak_force_N"] < 20.0, s
assert s["cycles"] > 10000 and s["images"] > 50 and s["provenance"]["tool"] == "execute-scan"
f = h5py.File(sys.argv[2], "r")
assert f["streams/ultrasound/frames"].shape[0] == s["images"]
assert f["streams/probe_pose/t"].shape[0] > 2000 and f["streams/joint_state/q"].shape[1] == 7
assert json.loads(f["metadata/scan"][()])["completed"]
PY
# The session replays (its probe_pose and wrench are in the phantom frame).
"$E" --replay "$WORK/scan.h5" -o "$WORK/replay.h5" --summary "$WORK/r.json" --no-images --record-rate 100 -q \
  && pass || fail "replay of a robot session"
/usr/bin/python3 -c "
import json; s=json.load(open('$WORK/r.json')); assert s['source']=='replay' and s['completed'], s
assert s['force_samples'] > 3000 and s['peak_force_N'] < 20.0, s" && pass || fail "replay summary"

# The paper's replay: the synthetic expert's six-minute exam (no images, to keep the suite
# short), pose from the tracker, n from the streaming POD, F_d = the expert's force.
"$BIN/phantom-sim" freehand -o "$WORK/expert.h5" --no-images -q && pass || fail "expert exam"
"$E" --replay "$WORK/expert.h5" -o "$WORK/expert-replay.h5" --summary "$WORK/er.json" --no-images --record-rate 20 -q \
  && pass || fail "expert replay"
/usr/bin/python3 -c "
import json; s=json.load(open('$WORK/er.json')); assert s['completed'] and s['source']=='replay', s
assert max(s['position_error_mean_m']) < 3e-3 and s['follow_duration_s'] > 350, s
assert max(s['force_error_mean_N']) < 0.5 and max(s['orientation_error_mean_deg']) < 2.0, s" \
  && pass || fail "expert replay figures"

# The trimmed survey reference (trim-scan: areas of interest joined by lift-off bridges) replays too.
"$BIN/trim-scan" "$WORK/expert.h5" -o "$WORK/trimmed.h5" -q && pass || fail "trim the exam"
"$E" --replay "$WORK/trimmed.h5" -o "$WORK/trimmed-replay.h5" --summary "$WORK/tr.json" --no-images --record-rate 20 -q \
  && pass || fail "replay of the trimmed exam"
/usr/bin/python3 -c "
import json; s=json.load(open('$WORK/tr.json')); assert s['completed'] and max(s['position_error_mean_m']) < 3e-3, s" \
  && pass || fail "trimmed replay figures"

# A frozen F/T stops the arm: exit 3, the session up to the stop is kept.
echo '{"sim": {"fault_ft_freeze_at_s": 2.0, "images": false}}' > "$WORK/freeze.json"
"$E" "$PATH_JSON" -o "$WORK/stop.h5" --config "$WORK/freeze.json" --summary "$WORK/stop.json" -q 2>"$WORK/err"
rc=$?
[ "$rc" = 3 ] && pass || fail "frozen F/T exit $rc: $(cat "$WORK/err")"
grep -q "session saved" "$WORK/err" && pass || fail "stop message: $(cat "$WORK/err")"
/usr/bin/python3 -c "
import json; s=json.load(open('$WORK/stop.json')); e=s['safety_events'][-1]
assert s['safety_stop'] and e['kind']=='stale_sensor' and e['stop'] and abs(e['t_s']-2.005) < 0.002, s" \
  && pass || fail "stop summary"
h5dump -H "$WORK/stop.h5" >/dev/null && pass || fail "stopped session readable"

# More of the safety events through the tool (tests/test_scan_safety_stops.cpp has every kind):
# the exit code, the stopping event in the summary and in the session, the samples up to it, the
# sensed force within the stop threshold. A stop 0.1 N above the 15 N cap: under the paper's law alone (no observer) the follow's force
# ripple passes it (exit 3, lifted off); the stop at a fifth of the velocity limits: the move to
# the start passes it (exit 3); a 2 s budget for the 4.7 s move: a phase timeout (exit 1); the
# phantom 70 mm higher than calibrated (sim.fault_phantom_offset_m): the descent to the stand-off
# runs into it, a force stop at 35 N, lifted off (exit 3); 100 mm lower: no contact (exit 1).
echo '{"safety": {"force_cap_N": 15, "force_stop_N": 15.1}, "compensation": {"disturbance_observer": false, "friction_compensation": false}, "sim": {"images": false}}' > "$WORK/fstop.json"
echo '{"safety": {"joint_velocity_fraction": 0.2, "soft_velocity_fraction": 0.1}, "sim": {"images": false}}' \
  > "$WORK/vstop.json"
echo '{"runner": {"move_budget_s": 2}, "sim": {"images": false}}' > "$WORK/tstop.json"
echo '{"sim": {"fault_phantom_offset_m": [0, 0, 0.07], "images": false}}' > "$WORK/high.json"
echo '{"sim": {"fault_phantom_offset_m": [0, 0, -0.1], "images": false}}' > "$WORK/low.json"
for c in "fstop 3 force_stop" "vstop 3 joint_velocity_stop" "tstop 1 phase_timeout" "high 3 force_stop" \
  "low 1 no_contact"; do
  set -- $c
  "$E" "$PATH_JSON" -o "$WORK/$1.h5" --config "$WORK/$1.json" --summary "$WORK/$1-s.json" --record-rate 200 -q \
    2>"$WORK/$1.err"
  rc=$?
  [ "$rc" = "$2" ] && pass || fail "$1: exit $rc, expected $2: $(cat "$WORK/$1.err")"
  /usr/bin/python3 - "$WORK/$1-s.json" "$WORK/$1.h5" "$3" <<'PY' && pass || fail "$1: summary and session"
import json, sys, h5py, numpy as np
s = json.load(open(sys.argv[1])); kind = sys.argv[3]
e = s["safety_events"][-1]
assert not s["completed"] and e["kind"] == kind and e["stop"], s
assert s["safety_stop"] == (kind not in ("phase_timeout", "no_contact")), s
f = h5py.File(sys.argv[2], "r")
events = json.loads(f["metadata/safety_events"][()])
assert events[-1]["kind"] == kind and abs(events[-1]["t_s"] - e["t_s"]) < 1e-9, events
t = f["streams/probe_pose/t"][()]
assert len(t) > 100 and t[-1] <= e["t_s"] and t[-1] > e["t_s"] - 0.007, (t[-1], e)
force = np.linalg.norm(f["streams/wrench/force"][()], axis=1)
stop_N = json.loads(f["metadata/configuration"][()])["safety"]["force_stop_N"]
assert force.max() <= s["force_cap_N"] + (stop_N - s["force_cap_N"]), force.max()
if kind == "force_stop":
    assert s["retracted_after_stop_m"] > 0.04 and stop_N < e["value"] < stop_N + 0.5, s
PY
done

# Refusals before the arm moves: exit 2, the file named, no output.
O="$WORK/never.h5"
/usr/bin/python3 - "$PATH_JSON" "$WORK" <<'PY'
import json, sys, copy
d = json.load(open(sys.argv[1])); w = sys.argv[2]
bad = copy.deepcopy(d); bad["waypoints"][5]["position_m"][1] = None          # NaN written by a JSON library
json.dump(bad, open(w + "/nan.json", "w"))
bad = copy.deepcopy(d); bad["waypoints"][5]["t_s"] = bad["waypoints"][4]["t_s"]
json.dump(bad, open(w + "/time.json", "w"))
bad = copy.deepcopy(d); bad["waypoints"][3]["orientation_wxyz"] = [1, 1, 0, 0]
json.dump(bad, open(w + "/quat.json", "w"))
bad = copy.deepcopy(d)
for p in bad["waypoints"]: p["position_m"][0] += 0.2                          # off the bed, past the arm's reach
json.dump(bad, open(w + "/far.json", "w"))
open(w + "/trunc.json", "w").write(open(sys.argv[1]).read()[:500])
PY
expect_exit 2 "$O" "nan.json" -- "$E" "$WORK/nan.json" -o "$O"
expect_exit 2 "$O" "does not increase" -- "$E" "$WORK/time.json" -o "$O"
expect_exit 2 "$O" "unit quaternion" -- "$E" "$WORK/quat.json" -o "$O"
expect_exit 2 "$O" "far.json" -- "$E" "$WORK/far.json" -o "$O"
expect_exit 2 "$O" "trunc.json" -- "$E" "$WORK/trunc.json" -o "$O"
# URDFs: a joint missing (6 DOF), a moving link without <inertial>, not XML at all.
/usr/bin/python3 - "$URDF" "$WORK" <<'PY'
import re, sys
u = open(sys.argv[1]).read(); w = sys.argv[2]
six = re.sub(r'<joint name="panda_joint7" type="revolute">', '<joint name="panda_joint7" type="fixed">', u)
open(w + "/six.urdf", "w").write(six)
link5 = re.search(r'(<link name="panda_link5">.*?</link>)', u, re.S).group(1)
open(w + "/noinertia.urdf", "w").write(u.replace(link5, re.sub(r'<inertial>.*?</inertial>', '', link5, flags=re.S)))
open(w + "/junk.urdf", "w").write("this is not a robot")
PY
expect_exit 2 "$O" "six.urdf" -- "$E" "$PATH_JSON" -o "$O" --robot "$WORK/six.urdf"
expect_exit 2 "$O" "noinertia.urdf" -- "$E" "$PATH_JSON" -o "$O" --robot "$WORK/noinertia.urdf"
expect_exit 2 "$O" "junk.urdf" -- "$E" "$PATH_JSON" -o "$O" --robot "$WORK/junk.urdf"
# Configs: a misspelt key, a stop threshold below the cap.
echo '{"gains": {"kp_motion_translaton": 100}}' > "$WORK/typo.json"
echo '{"safety": {"force_cap_N": 30, "force_stop_N": 25}}' > "$WORK/caps.json"
expect_exit 2 "$O" "typo.json" -- "$E" "$PATH_JSON" -o "$O" --config "$WORK/typo.json"
expect_exit 2 "$O" "force_stop_N" -- "$E" "$PATH_JSON" -o "$O" --config "$WORK/caps.json"
# The effective configuration prints as JSON that is itself a valid configuration.
"$E" --print-config --beta 0 > "$WORK/eff.json" && pass || fail "--print-config"
/usr/bin/python3 -c "import json; c=json.load(open('$WORK/eff.json')); assert c['force_modulation']['beta_per_m']==0 and c['safety']['force_cap_N']==20
# The Panda's defaults (the arm decides them): its identified friction in the plant and fed forward.
assert c['sim']['friction_model']=='sigmoid' and c['compensation']['friction_model']=='sigmoid', (c['sim'], c['compensation'])" \
  && pass || fail "printed config"
"$E" "$PATH_JSON" -o "$WORK/eff.h5" --config "$WORK/eff.json" --no-images -q && pass || fail "printed config runs"
# A description whose tree has two leaves (a camera bracket on link 4 besides the flange): the
# flange must be named, and once it is (--tip-link, or tip_link in the configuration) the arm
# runs the stretch as the plain Panda does.
/usr/bin/python3 - "$URDF" "$WORK/two-leaves.urdf" <<'PY'
import sys
text = open(sys.argv[1]).read()
bracket = """  <link name="camera_bracket"/>
  <joint name="camera_bracket_joint" type="fixed">
    <parent link="panda_link4"/>
    <child link="camera_bracket"/>
    <origin xyz="0 0.05 0" rpy="0 0 0"/>
  </joint>
</robot>"""
open(sys.argv[2], "w").write(text.replace("</robot>", bracket))
PY
expect_exit 2 "$O" "name the flange link (tip_link in the scan configuration, or --tip-link)" -- \
  "$E" "$PATH_JSON" -o "$O" --robot "$WORK/two-leaves.urdf"
"$E" "$PATH_JSON" -o "$WORK/tip.h5" --robot "$WORK/two-leaves.urdf" --tip-link panda_link8 --summary "$WORK/tip.json" \
  --no-images --record-rate 100 -q && pass || fail "two leaves with --tip-link"
echo '{"tip_link": "panda_link8"}' > "$WORK/tip-config.json"
"$E" "$PATH_JSON" -o "$WORK/tip2.h5" --robot "$WORK/two-leaves.urdf" --config "$WORK/tip-config.json" \
  --summary "$WORK/tip2.json" --no-images --record-rate 100 -q && pass || fail "two leaves with tip_link in the config"
/usr/bin/python3 -c "
import json; a=json.load(open('$WORK/tip.json')); b=json.load(open('$WORK/tip2.json'))
assert a['completed'] and max(a['position_error_mean_m']) < 2e-3 and a['peak_force_N'] < 20.0, a
assert a['position_error_mean_m'] == b['position_error_mean_m'] and a['peak_force_N'] == b['peak_force_N']" \
  && pass || fail "the named flange runs the stretch"
expect_exit 2 "$O" "tip link 'no_such_link' is not in the URDF" -- \
  "$E" "$PATH_JSON" -o "$O" --robot "$WORK/two-leaves.urdf" --tip-link no_such_link
# Usage.
expect_exit 2 "$O" "either" -- "$E" -o "$O"
expect_exit 2 "$O" "expected sim or redis://" -- "$E" "$PATH_JSON" -o "$O" --arm franka
expect_exit 2 "" "output exists" -- "$E" "$PATH_JSON" -o "$WORK/scan.h5"
finish
