#!/usr/bin/python3
"""Regenerate the small fixture inputs in examples/ (fixed seed, deterministic).

  examples/expert_forces.csv   10 s of a hand-held probe's contact force at 1 kHz (t,fx,fy,fz)
  examples/session_small.h5    a robus-session 1.0 file written with h5py straight from
                               schemas/session.md (wrench, probe pose, 8 B-mode frames from the
                               PLUS N-wire sweep, two narration annotations)
  examples/images/*.png        four B-mode frames for dhash-compare (copied from tests/data/dhash)

Needs python3-numpy, python3-h5py, python3-pil. Run from the repository root.
"""
import json
import math
import os
import shutil

import h5py
import numpy as np
from PIL import Image

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
EX = os.path.join(ROOT, "examples")
FRAMES = os.path.join(ROOT, "tests", "data", "dhash")


def forces(rng, n=10000, rate=1000.0):
    t = np.arange(n) / rate
    # Direction follows a curved surface while the probe slides: tilt up to 25 degrees.
    az = 2 * math.pi * 0.07 * t
    tilt = math.radians(25) * np.sin(2 * math.pi * 0.05 * t)
    d = np.stack([np.sin(tilt) * np.cos(az), np.sin(tilt) * np.sin(az), -np.cos(tilt)], axis=1)
    mag = 12.5 + 6.0 * np.sin(2 * math.pi * 0.11 * t) + 1.0 * np.sin(2 * math.pi * 0.9 * t)
    f = d * mag[:, None] + rng.normal(0.0, [0.12, 0.08, 0.05], size=(n, 3))
    return t, f


def main():
    rng = np.random.default_rng(20261213)
    os.makedirs(os.path.join(EX, "images"), exist_ok=True)
    t, f = forces(rng)
    with open(os.path.join(EX, "expert_forces.csv"), "w") as out:
        out.write("t,fx,fy,fz\n")
        for ti, fi in zip(t, f):
            out.write("%.3f,%.4f,%.4f,%.4f\n" % (ti, fi[0], fi[1], fi[2]))

    names = sorted(p for p in os.listdir(FRAMES) if p.startswith("NwirePhantomFreehand_"))
    chosen = names[::max(1, len(names) // 8)][:8]
    frames = np.stack([np.asarray(Image.open(os.path.join(FRAMES, p)).convert("L")) for p in chosen])

    path = os.path.join(EX, "session_small.h5")
    if os.path.exists(path):
        os.remove(path)
    with h5py.File(path, "w", track_order=True) as h:
        h.attrs["format"] = "robus-session"
        h.attrs["format_version"] = "1.0"
        h.attrs["provenance"] = json.dumps({"tool": "scripts/make-examples.py", "version": "0.1.0",
                                            "command_line": "python3 scripts/make-examples.py",
                                            "created_utc": "2026-12-13T00:00:00Z"})
        s = h.create_group("streams")
        w = s.create_group("wrench")
        w.attrs["frame"] = "phantom"
        w.attrs["convention"] = "force applied by the probe on the tissue"
        w.create_dataset("t", data=t, maxshape=(None,), chunks=True).attrs["units"] = "s"
        w.create_dataset("force", data=f, maxshape=(None, 3), chunks=True, compression="gzip").attrs["units"] = "N"
        w.create_dataset("torque", data=np.zeros_like(f), maxshape=(None, 3), chunks=True).attrs["units"] = "N m"
        p = s.create_group("probe_pose")
        p.attrs["frame"] = "phantom"
        p.attrs["body"] = "probe"
        tp = np.arange(0, 10, 1 / 120.0)
        pos = np.stack([0.05 * np.sin(0.3 * tp), 0.1 * tp / 10 - 0.05, 0.12 + 0.005 * np.cos(tp)], axis=1)
        ang = 0.2 * np.sin(0.4 * tp)
        quat = np.stack([np.cos(ang / 2), np.sin(ang / 2), 0 * tp, 0 * tp], axis=1)
        p.create_dataset("t", data=tp, maxshape=(None,), chunks=True).attrs["units"] = "s"
        p.create_dataset("position", data=pos, maxshape=(None, 3), chunks=True).attrs["units"] = "m"
        q = p.create_dataset("orientation", data=quat, maxshape=(None, 4), chunks=True)
        q.attrs["units"] = "1"
        q.attrs["component_order"] = "w,x,y,z"
        p.create_dataset("status", data=np.ones(len(tp), dtype=np.uint8), maxshape=(None,), chunks=True)
        u = s.create_group("ultrasound")
        tu = np.arange(len(frames)) / 7.0
        u.create_dataset("t", data=tu, maxshape=(None,), chunks=True).attrs["units"] = "s"
        u.create_dataset("frames", data=frames, maxshape=(None,) + frames.shape[1:],
                         chunks=(1,) + frames.shape[1:], compression="gzip", shuffle=True)
        u.attrs["pixel_spacing_m"] = np.array([1.9e-4, 1.9e-4])
        u.attrs["image_to_probe"] = np.eye(4).reshape(-1)
        a = h.create_group("annotations")
        a.create_dataset("t_start", data=np.array([0.5, 5.0]))
        a.create_dataset("t_end", data=np.array([4.5, 9.5]))
        st = h5py.string_dtype("utf-8")
        a.create_dataset("organ", data=np.array(["liver", "gallbladder"], dtype=object), dtype=st)
        a.create_dataset("plane", data=np.array(["sagittal", "transverse"], dtype=object), dtype=st)
        a.create_dataset("text", data=np.array(["right lobe", "fundus to neck"], dtype=object), dtype=st)
        m = h.create_group("metadata")
        m.create_dataset("calibration", data=json.dumps({"image_to_probe": np.eye(4).tolist()}), dtype=st)

    # Two pairs for the paper's dHash figure: frames far apart in the sweep, and near-repeats.
    picks = [names[2], names[len(names) // 2], names[3], names[len(names) // 2 + 1]]
    for i, name in enumerate(picks):
        shutil.copyfile(os.path.join(FRAMES, name), os.path.join(EX, "images", "frame%d.png" % i))
    print("wrote", os.path.join(EX, "expert_forces.csv"), path, "and", len(picks), "images")


if __name__ == "__main__":
    main()
