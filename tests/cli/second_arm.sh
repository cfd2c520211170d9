# A second vendor's 7-DOF arm through execute-scan with a configuration change only: the KUKA
# LBR iiwa 14 of examples/robots/iiwa14.urdf (two leaf links) with
# examples/scan-config-iiwa14.json. Without the flange named it is refused; with the flange but
# the Panda's start posture it is refused before it moves; with its configuration it follows a
# stretch and a whole five-leg sweep within the tracking figures measured on it (docs/robots.md).
source "$(dirname "$0")/lib.sh"
E="$BIN/execute-scan"
EX="$SRC/examples"
IIWA="$EX/robots/iiwa14.urdf"
CONFIG="$EX/scan-config-iiwa14.json"
O="$WORK/never.h5"

# Two leaves (the flange and a marker bracket on link 7): the flange must be named.
expect_exit 2 "$O" "name the flange link (tip_link in the scan configuration, or --tip-link)" -- \
  "$E" "$EX/paths/transverse-excerpt.json" -o "$O" --robot "$IIWA"
# The flange named but no start posture for this arm: the Panda's default bends joint 4 past the
# iiwa's 120 deg, which is refused before the arm moves (exit 2, not a stop at the first cycle).
expect_exit 2 "$O" "sim.initial_q_rad: joint 4 ('iiwa_joint_4')" -- \
  "$E" "$EX/paths/transverse-excerpt.json" -o "$O" --robot "$IIWA" --tip-link iiwa_link_ee --no-images
# The configuration holds the flange, the tool, the bed placement, gains and start posture.
"$E" --print-config --config "$CONFIG" --robot "$IIWA" > "$WORK/eff.json" && pass || fail "--print-config of the iiwa configuration"
/usr/bin/python3 -c "
import json; c = json.load(open('$WORK/eff.json'))
assert c['tip_link'] == 'iiwa_link_ee' and c['sim']['initial_q_rad'][3] == -1.5, c
assert c['phantom_in_base']['translation_m'] == [0.64, 0.0, 0.1], c['phantom_in_base']
# Not the Panda: no identified friction fed forward (it is the Panda's), none added to the plant.
assert c['compensation']['friction_model'] == 'none' and c['sim']['friction_model'] == 'none', c['compensation']" \
  && pass || fail "effective iiwa configuration"

# The transverse stretch and the sagittal lesion excerpt (five legs, 84 s), no images.
for n in transverse-excerpt sagittal-lesion-excerpt; do
  "$E" "$EX/paths/$n.json" --robot "$IIWA" --config "$CONFIG" -o "$WORK/$n.h5" --summary "$WORK/$n.json" \
    --no-images --record-rate 50 -q && pass || fail "iiwa on $n"
done
/usr/bin/python3 - "$WORK" "$IIWA" <<'PY' && pass || fail "iiwa tracking figures"
import json, sys, h5py
import xml.etree.ElementTree as ET
work, urdf = sys.argv[1], sys.argv[2]
# Bounds: measured on this arm (mean position error per phantom axis, p95, orientation, force
# error, peak force) with margin; the Panda on the same paths: docs/robots.md.
bounds = {  # name: (mean mm, p95 mm, orientation mean deg, force error mean N, peak N)
    "transverse-excerpt": (3.0, 3.5, 1.0, 0.15, 17.0),
    "sagittal-lesion-excerpt": (1.2, 2.5, 0.6, 0.15, 17.0),
}
lower, upper = [], []
for j in ET.parse(urdf).getroot().iter("joint"):
    if j.get("type") == "revolute":
        lim = j.find("limit")
        lower.append(float(lim.get("lower"))); upper.append(float(lim.get("upper")))
assert len(lower) == 7
for name, (pos, p95, ori, force, peak) in bounds.items():
    s = json.load(open(f"{work}/{name}.json"))
    assert s["completed"] and not s["safety_stop"] and not s["safety_events"], (name, s["stop_reason"])
    assert s["follow_duration_s"] > 3.9 and s["force_samples"] > 3000, (name, s["follow_duration_s"])
    mean_mm = [1e3 * v for v in s["position_error_mean_m"]]
    p95_mm = [1e3 * v for v in s["position_error_p95_m"]]
    assert max(mean_mm) < pos and max(p95_mm) < p95, (name, mean_mm, p95_mm)
    assert max(s["orientation_error_mean_deg"]) < ori, (name, s["orientation_error_mean_deg"])
    assert max(s["force_error_mean_N"]) < force, (name, s["force_error_mean_N"])
    assert s["peak_force_N"] < peak < s["force_cap_N"], (name, s["peak_force_N"])
    # Every joint stayed well inside the iiwa's own limits (not the Panda's).
    q = h5py.File(f"{work}/{name}.h5", "r")["streams/joint_state/q"][()]
    margin = min(min(q[:, i].min() - lower[i], upper[i] - q[:, i].max()) for i in range(7))
    assert margin > 0.1, (name, margin)
    print("%s: mean [%.2f %.2f %.2f] mm, p95 max %.2f mm, orientation max %.2f deg, force max %.3f N, "
          "peak %.2f N, joint margin %.2f rad" % ((name,) + tuple(mean_mm) + (max(p95_mm),
          max(s["orientation_error_mean_deg"]), max(s["force_error_mean_N"]), s["peak_force_N"], margin)))
PY
finish
