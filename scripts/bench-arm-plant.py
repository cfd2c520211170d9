#!/usr/bin/env python3
"""Robustness of the scan on an honest simulated plant (issue 22).

Runs execute-scan on a planned sweep (default examples/paths/sagittal-lesion-excerpt.json) once per
row of a table, each row a "sim" section (the plant) and, for the ablation, a "compensation"
and a "gains" section (which compensation is on), and prints a Markdown table of the outcome: exit code,
completion, mean tracking error (mm, phantom x/y/z), force error p95 along the normal (N), the
peak sensed force (N) against the cap, the time to the start of the follow (s) and the stop's
message when it stopped.

Usage: scripts/bench-arm-plant.py [--bin build/bin] [--path PATH.json] [--table plant|ablation|issue]
                                  [--out DIR] [--rows NAME,NAME]
`--table issue` is the issue's table on keys every build knows (for the build before the change).
"""
import argparse
import json
import os
import subprocess
import sys
import tempfile
import time

IDENTIFIED = {"friction_model": "panda_identified"}

ISSUE_ROWS = [
    ("default", {}),
    ("joint_friction 0.3 N m", {"joint_friction": 0.3}),
    ("joint_friction 0.45 N m", {"joint_friction": 0.45}),
    ("joint_friction 0.6 N m", {"joint_friction": 0.6}),
    ("payload_error_kg 1.0", {"payload_error_kg": 1.0}),
    ("payload_error_kg 1.5", {"payload_error_kg": 1.5}),
    ("friction 0.6, payload 1.0, damping 1.0, noise 0.1",
     {"joint_friction": 0.6, "payload_error_kg": 1.0, "joint_damping": 1.0, "torque_noise_Nm": 0.1}),
]

PLANT_ROWS = ISSUE_ROWS + [
    ("payload_error_kg -1.0", {"payload_error_kg": -1.0}),
    ("Panda identified friction (Gaz et al.)", dict(IDENTIFIED)),
    ("Stribeck 0.4 / 0.6 N m, 0.05 rad/s, viscous 0.2",
     {"friction_model": "stribeck", "coulomb_friction_Nm": 0.4, "static_friction_Nm": 0.6,
      "stribeck_velocity_rad_per_s": 0.05, "viscous_friction_Nms": 0.2}),
    ("latency 1 cycle", {"command_latency_cycles": 1}),
    ("latency 2 cycles", {"command_latency_cycles": 2}),
    ("F/T bias drift 0.05 N/s", {"ft_bias_drift_N_per_s": 0.05}),
    ("honest: identified, payload 1.0, latency 1, noise 0.1, drift 0.02",
     dict(IDENTIFIED, payload_error_kg=1.0, command_latency_cycles=1, torque_noise_Nm=0.1,
          ft_bias_drift_N_per_s=0.02)),
]

HONEST = dict(IDENTIFIED, joint_friction=0.3, payload_error_kg=1.0, command_latency_cycles=1,
              torque_noise_Nm=0.1, ft_bias_drift_N_per_s=0.02)
# Where the simulated payload sits (sim.payload_offset_m, 0.05 m along the last link's z) in the
# flange frame (the Panda's flange is 0.107 m further along that z): the configured tool's centre.
PAYLOAD_COM_IN_FLANGE = [0.0, 0.0, 0.05 - 0.107]
NO_DRAG = {"contact_drag_feedforward": 0.0}
LAW_ALONE = {"disturbance_observer": False, "friction_compensation": False}
# (name, sim, compensation, gains)
ABLATION_ROWS = [
    ("all compensation on", HONEST, {}, {}),
    ("disturbance observer off", HONEST, {"disturbance_observer": False}, {}),
    ("friction feed-forward off", HONEST, {"friction_compensation": False}, {}),
    ("contact drag feed-forward off", HONEST, {}, NO_DRAG),
    ("observer and feed-forwards off (the paper's law alone)", HONEST, LAW_ALONE, NO_DRAG),
    ("the law alone, tool mass configured 1.0 kg at the payload", HONEST,
     dict(LAW_ALONE, tool_mass_kg=1.0, tool_com_m=PAYLOAD_COM_IN_FLANGE), NO_DRAG),
    ("all on, tool mass configured 1.0 kg at the payload", HONEST,
     {"tool_mass_kg": 1.0, "tool_com_m": PAYLOAD_COM_IN_FLANGE}, {}),
]


def run_row(args, tmp, name, sim, controller, gains):
    cfg = {"sim": sim}
    if controller:
        cfg["compensation"] = controller
    if gains:
        cfg["gains"] = gains
    cfg_path = os.path.join(tmp, "config.json")
    with open(cfg_path, "w") as f:
        json.dump(cfg, f)
    summary = os.path.join(tmp, "summary.json")
    if os.path.exists(summary):
        os.remove(summary)
    cmd = [os.path.join(args.bin, "execute-scan"), args.path, "--config", cfg_path, "--no-images", "--record-rate",
           "50", "-o", os.path.join(tmp, "scan.h5"), "--summary", summary, "--force", "-q"]
    start = time.time()
    p = subprocess.run(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    wall = time.time() - start
    s = json.load(open(summary)) if os.path.exists(summary) else {}
    err_lines = [l for l in p.stderr.splitlines() if l.strip()]
    msg = err_lines[-1] if (p.returncode != 0 and err_lines) else ""
    row = {"name": name, "exit": p.returncode, "wall_s": wall, "summary": s, "message": msg}
    print("  %s: exit %d in %.0f s wall" % (name, p.returncode, wall), file=sys.stderr)
    return row


def fmt_row(r):
    s = r["summary"]
    pos = s.get("position_error_mean_m")
    pos_txt = " / ".join("%.2f" % (1000 * v) for v in pos) if pos and s.get("motion_samples", 0) else "-"
    fe = s.get("force_error_p95_N")
    fe_txt = "%.2f" % fe[1] if fe and s.get("force_samples", 0) else "-"
    peak = s.get("peak_force_N")
    peak_txt = "%.1f" % peak if peak is not None else "-"
    follow = s.get("phase_start_s", {}).get("follow")
    follow_txt = "%.1f" % follow if follow is not None else "-"
    done = "completes" if s.get("completed") else "stops"
    msg = r["message"].replace("|", "/")[:140]
    return "| %s | %d | %s | %s | %s | %s | %s | %s |" % (r["name"], r["exit"], done, pos_txt, fe_txt, peak_txt,
                                                       follow_txt, msg)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--bin", default="build/bin")
    ap.add_argument("--path", default="examples/paths/sagittal-lesion-excerpt.json")
    ap.add_argument("--table", choices=["plant", "ablation", "issue"], default="plant")
    ap.add_argument("--rows", default="", help="only these rows (comma-separated names' prefixes)")
    ap.add_argument("--out", default="", help="also write the rows as JSON here")
    args = ap.parse_args()
    rows = {"plant": [(n, s, {}, {}) for n, s in PLANT_ROWS], "issue": [(n, s, {}, {}) for n, s in ISSUE_ROWS],
            "ablation": ABLATION_ROWS}[args.table]
    if args.rows:
        wanted = [w.strip() for w in args.rows.split(",")]
        rows = [r for r in rows if any(r[0].startswith(w) for w in wanted)]
    results = []
    with tempfile.TemporaryDirectory() as tmp:
        for name, sim, controller, gains in rows:
            results.append(run_row(args, tmp, name, sim, controller, gains))
    print("| plant | exit | result | position error mean x/y/z (mm) | force error p95, phantom y (N) | peak force (N) | "
          "follow from (s) | stop |")
    print("|---|---|---|---|---|---|---|---|")
    for r in results:
        print(fmt_row(r))
    if args.out:
        with open(args.out, "w") as f:
            json.dump([{k: v for k, v in r.items()} for r in results], f, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
