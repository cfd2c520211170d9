#!/usr/bin/python3
"""A RIBS.json (schemas/ribs.schema.json) made from the digital phantom's ground truth instead of
by touch: test input for the rib-aware sweeps (plan-sweep under-rib / soft-tissue) while probe-ribs
is not there, and a reference to compare probe-ribs with. It is NOT a measurement.

For every lateral leg of a sagittal PATH.json (head to toe) it takes the centre point (half the
leg's arc length). Rows whose centre lies over the ribs (z > b(x), the true costal margin of
`phantom-sim truth`) are rib rows; the first soft centre is boundary.start_m (where Algorithm 2
initialises b_l and b_r). On that row (the text: "the stiffness measured at points to the left
and right of the soft tissue center point") and every later one it walks from the centre along the leg to the left
(-x) and to the right (+x) until the leg crosses the true margin, and puts the boundary point
OFFSET (drawn uniformly from --offset-min..--offset-max, fixed --seed) back along the leg toward
the centre: the medial rib-adjacent point, a few mm caudal/medial of the margin, as a 10 mm
probing step would leave it. A side whose leg never crosses the margin is a "border" row and ends
that side. Stiffnesses are the truth's stiffness grid at the point (nearest node).

  scripts/make-ribs-fixture.py SAGITTAL.json TRUTH.json -o RIBS.json [--seed 1]
      [--offset-min 0.003] [--offset-max 0.005]
"""
import argparse
import datetime
import json
import os
import sys

import numpy as np


def margin_function(truth):
    """z = b(x) of the true costal margin: the truth's left and right polylines, linearly
    extrapolated beyond their lateral ends along the last segment."""
    left = np.array(truth["rib_boundary"]["left"], dtype=float)
    right = np.array(truth["rib_boundary"]["right"], dtype=float)
    pts = np.vstack([left[::-1], right])
    order = np.argsort(pts[:, 0], kind="stable")
    xs, zs = pts[order, 0], pts[order, 2]
    xs, idx = np.unique(xs, return_index=True)
    zs = zs[idx]

    def b(x):
        if x < xs[0]:
            s = (zs[1] - zs[0]) / (xs[1] - xs[0])
            return zs[0] + s * (x - xs[0])
        if x > xs[-1]:
            s = (zs[-1] - zs[-2]) / (xs[-1] - xs[-2])
            return zs[-1] + s * (x - xs[-1])
        return float(np.interp(x, xs, zs))

    return b


def stiffness_lookup(truth):
    g = truth["stiffness"]["grid"]
    gx, gz = np.array(g["x_m"], dtype=float), np.array(g["z_m"], dtype=float)
    k = np.array(g["k_N_per_m"], dtype=object)

    def at(p):
        i = int(np.argmin(np.abs(gz - p[2])))
        j = int(np.argmin(np.abs(gx - p[0])))
        v = k[i][j] if len(k) == len(gz) else k[j][i]
        return None if v is None else float(v)

    return at


def arc(points):
    d = np.linalg.norm(np.diff(points, axis=0), axis=1)
    return np.concatenate([[0.0], np.cumsum(d)])


def point_at(points, cum, s):
    s = min(max(s, 0.0), cum[-1])
    i = min(int(np.searchsorted(cum, s, side="right")) - 1, len(points) - 2)
    i = max(i, 0)
    seg = cum[i + 1] - cum[i]
    a = 0.0 if seg <= 0 else (s - cum[i]) / seg
    return points[i] + a * (points[i + 1] - points[i])


def created_utc():
    # SOURCE_DATE_EPOCH pins the time, as for the robus tools.
    t = os.environ.get("SOURCE_DATE_EPOCH")
    when = datetime.datetime.fromtimestamp(int(t), datetime.timezone.utc) if t else datetime.datetime.now(datetime.timezone.utc)
    return when.strftime("%Y-%m-%dT%H:%M:%SZ")


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("sagittal")
    ap.add_argument("truth")
    ap.add_argument("-o", "--output", required=True)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--offset-min", type=float, default=0.003)
    ap.add_argument("--offset-max", type=float, default=0.005)
    a = ap.parse_args()
    path = json.load(open(a.sagittal))
    truth = json.load(open(a.truth))
    b = margin_function(truth)
    k_at = stiffness_lookup(truth)
    rng = np.random.default_rng(a.seed)
    wps = np.array([w["position_m"] for w in path["waypoints"]], dtype=float)

    def is_rib(p):
        return p[2] > b(p[0])

    measurements, rows, centres = [], [], []
    left, right = [], []
    start = None
    soft_found = False
    side_done = {"left": False, "right": False}

    def measure(row, leg, side, offset, p):
        k = k_at(p)
        measurements.append({"index": len(measurements), "row": row, "leg": leg, "side": side, "offset_m": offset,
                             "position_m": [float(v) for v in p], "stiffness_N_per_m": k,
                             "class": "rib" if is_rib(p) else "soft", "status": "ok",
                             "detail": "fixture: classified by the phantom's true costal margin, not measured"})

    lateral = [(i, l) for i, l in enumerate(path["legs"]) if l["kind"] == "lateral"]
    for row, (leg, l) in enumerate(lateral):
        w0, w1 = l["waypoints"]
        pts = wps[w0:w1 + 1]
        cum = arc(pts)
        s_c = 0.5 * cum[-1]
        c = point_at(pts, cum, s_c)
        centres.append([float(v) for v in c])
        entry = {"row": row, "leg": leg, "centre_m": [float(v) for v in c]}
        if not soft_found:
            measure(row, leg, "centre", 0.0, c)
            entry["centre_class"] = "rib" if is_rib(c) else "soft"
            if is_rib(c):
                rows.append(entry)
                continue
            # The first soft centre: Algorithm 2's start, and (as the text says) the first row
            # searched to the left and right.
            soft_found = True
            start = c
        else:
            entry["centre_class"] = "not_measured"
        # Along the leg toward -x and toward +x: arc length grows in the direction the leg runs.
        runs_left = pts[-1][0] < pts[0][0]
        for side in ("left", "right"):
            if side_done[side]:
                entry[side] = {"status": "not_searched", "probes": 0}
                continue
            sign = 1.0 if (side == "left") == runs_left else -1.0  # +1: toward the leg's end
            step, s, prev = 0.0005, s_c, s_c
            crossing = None
            while 0.0 <= s <= cum[-1]:
                if is_rib(point_at(pts, cum, s)):
                    lo, hi = prev, s
                    for _ in range(30):
                        mid = 0.5 * (lo + hi)
                        if is_rib(point_at(pts, cum, mid)):
                            hi = mid
                        else:
                            lo = mid
                    crossing = hi
                    break
                prev = s
                s += sign * step
            if crossing is None:
                # Soft up to the lateral end of the leg: the side's search ends here.
                side_done[side] = True
                s_end = cum[-1] if sign > 0 else 0.0
                measure(row, leg, side, abs(s_end - s_c), point_at(pts, cum, s_end))
                entry[side] = {"status": "border", "boundary_m": None, "probes": 1}
                continue
            off = float(rng.uniform(a.offset_min, a.offset_max))
            s_b = crossing - sign * off
            p_b = point_at(pts, cum, s_b)
            p_r = point_at(pts, cum, crossing + sign * 0.001)
            measure(row, leg, side, abs(s_b - s_c), p_b)
            measure(row, leg, side, abs(crossing + sign * 0.001 - s_c), p_r)
            (left if side == "left" else right).append([float(v) for v in p_b])
            entry[side] = {"status": "boundary", "boundary_m": [float(v) for v in p_b],
                           "boundary_offset_m": abs(s_b - s_c),
                           "bracket_m": [abs(s_b - s_c), abs(crossing + sign * 0.001 - s_c)], "probes": 2}
        rows.append(entry)

    ribs_k = [m["stiffness_N_per_m"] for m in measurements if m["side"] == "centre" and m["class"] == "rib"]
    soft_k = [m["stiffness_N_per_m"] for m in measurements if m["side"] == "centre" and m["class"] == "soft"]
    k_rib = float(np.mean(ribs_k)) if ribs_k and None not in ribs_k else None
    doc = {
        "format": "robus-ribs", "format_version": "1.0", "frame": "phantom",
        "inputs": {"sagittal_path": a.sagittal, "truth": a.truth, "generator": "scripts/make-ribs-fixture.py",
                   "seed": a.seed, "offset_range_m": [a.offset_min, a.offset_max],
                   "note": "made from the phantom's ground truth, not by probing"},
        "strategy": "paper", "ratio": 0.8, "step_m": 0.01,
        "k_rib_N_per_m": k_rib,
        "k_soft_N_per_m": soft_k[0] if soft_k else None,
        "threshold_N_per_m": 0.8 * k_rib if k_rib else None,
        "measurements": measurements, "rows": rows,
        "boundary": {"left": left, "right": right, "start_m": None if start is None else [float(v) for v in start]},
        "lateral_centres": centres,
        "probe_count": len(measurements), "failed_count": 0, "probing_time_s": 0.0,
        "provenance": {"tool": "scripts/make-ribs-fixture.py", "version": "1.0",
                       "command_line": " ".join(sys.argv),
                       "created_utc": created_utc()},
    }
    with open(a.output, "w") as f:
        json.dump(doc, f, indent=1)
        f.write("\n")
    print(f"{a.output}: {len(rows)} rows, boundary {len(left)} left + {len(right)} right"
          f"{' + start' if start is not None else ''}", file=sys.stderr)


if __name__ == "__main__":
    main()
