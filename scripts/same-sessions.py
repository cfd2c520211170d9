#!/usr/bin/python3
"""Do two session trees hold the same results?  scripts/same-sessions.py DIR_A DIR_B

Compares every file of DIR_A with the file of the same relative path in DIR_B, leaving out what
is meant to differ between two runs: provenance (tool, command line, time), wall-clock times
(wall_s, seconds, stage times, planning and build seconds), and the paths of the two trees.
- JSON: the documents after removing those keys, numbers compared exactly.
- HDF5 (.h5): every dataset and attribute outside /provenance, exactly (NaN equals NaN).
- PLY/PCD/MHA/NRRD: the bytes after the header's provenance lines.
- PNG: the decoded pixels.
- HTML: skipped (the page embeds the JSON figures, which are compared).
Prints one line per differing or missing file and a summary; exits 0 when all are the same.
"""
import json
import math
import os
import re
import sys

TIME_KEYS = {"wall_s", "seconds", "planning_seconds", "build_seconds", "real_time_factor", "created_utc",
             "command_line", "provenance", "elapsed_s", "generation_s", "html_bytes"}
TIME_KEY_RE = re.compile(r"(_s|_seconds)$")


def strip_json(doc, root_a, root_b, parent=""):
    if isinstance(doc, dict):
        out = {}
        for k, v in doc.items():
            if k in TIME_KEYS:
                continue
            # Stage times of a report ("stages": {"poisson_s": ...}) are wall-clock times.
            if parent in ("stages", "timing", "times") and TIME_KEY_RE.search(k):
                continue
            out[k] = strip_json(v, root_a, root_b, k)
        return out
    if isinstance(doc, list):
        return [strip_json(v, root_a, root_b, parent) for v in doc]
    if isinstance(doc, str):
        return doc.replace(root_a, "ROOT").replace(root_b, "ROOT")
    return doc


def same_number(a, b):
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    return a == b


def json_diff(a, b, path=""):
    if type(a) != type(b) and not (isinstance(a, (int, float)) and isinstance(b, (int, float))):
        return f"{path or '/'}: {str(a)[:60]} vs {str(b)[:60]}"
    if isinstance(a, dict):
        for k in sorted(set(a) | set(b)):
            if k not in a or k not in b:
                return f"{path}/{k}: only in one"
            d = json_diff(a[k], b[k], f"{path}/{k}")
            if d:
                return d
        return None
    if isinstance(a, list):
        if len(a) != len(b):
            return f"{path}: {len(a)} vs {len(b)} items"
        for i, (x, y) in enumerate(zip(a, b)):
            d = json_diff(x, y, f"{path}[{i}]")
            if d:
                return d
        return None
    return None if same_number(a, b) else f"{path}: {a!r} vs {b!r}"


def h5_diff(pa, pb, ra, rb):
    import h5py
    import numpy as np
    with h5py.File(pa, "r") as fa, h5py.File(pb, "r") as fb:
        names_a, names_b = [], []
        fa.visit(names_a.append)
        fb.visit(names_b.append)
        keep = lambda n: not n.startswith("provenance")
        if sorted(filter(keep, names_a)) != sorted(filter(keep, names_b)):
            return "different datasets"
        for n in filter(keep, names_a):
            oa, ob = fa[n], fb[n]
            for k in oa.attrs:
                if "provenance" in k:
                    continue
                va, vb = oa.attrs[k], ob.attrs.get(k)
                if vb is None or not np.array_equal(np.asarray(va), np.asarray(vb)):
                    return f"{n} attribute {k}"
            if isinstance(oa, h5py.Dataset):
                va, vb = oa[()], ob[()]
                if isinstance(va, bytes) or (hasattr(va, "dtype") and va.dtype.kind in "OSU"):
                    if n.startswith("metadata"):
                        try:
                            ja, jb = json.loads(va), json.loads(vb)
                            d = json_diff(strip_json(ja, ra, rb), strip_json(jb, rb, ra))
                            if d:
                                return f"{n}: {d}"
                            continue
                        except (ValueError, TypeError):
                            pass
                    if not np.array_equal(np.asarray(va), np.asarray(vb)):
                        return n
                    continue
                va, vb = np.asarray(va), np.asarray(vb)
                if va.shape != vb.shape:
                    return f"{n}: shape {va.shape} vs {vb.shape}"
                if va.dtype.kind == "f":
                    if not np.array_equal(va, vb, equal_nan=True):
                        d = np.nanmax(np.abs(va.astype(float) - vb.astype(float)))
                        return f"{n}: largest difference {d:.3g}"
                elif not np.array_equal(va, vb):
                    return n
    return None


def header_stripped(path, root):
    data = open(path, "rb").read()
    lines = data.split(b"\n")
    # Provenance lives in the header: PLY comments, PCD '#' lines, MetaImage Robus* fields.
    keep = [l for l in lines[:200] if b"provenance" not in l.lower() and not l.startswith(b"Robus")
            and b'"created_utc"' not in l]
    head = b"\n".join(keep).replace(root.encode(), b"ROOT")
    return head + b"\n" + b"\n".join(lines[200:])


def png_diff(pa, pb):
    from PIL import Image
    import numpy as np
    a, b = np.asarray(Image.open(pa)), np.asarray(Image.open(pb))
    return None if a.shape == b.shape and np.array_equal(a, b) else "pixels differ"


def main():
    if len(sys.argv) != 3:
        print(__doc__.strip().splitlines()[0], file=sys.stderr)
        return 2
    ra, rb = (os.path.normpath(p) for p in sys.argv[1:])
    files = sorted(os.path.relpath(os.path.join(d, f), ra) for d, _, fs in os.walk(ra) for f in fs)
    differ = same = 0
    for rel in files:
        pa, pb = os.path.join(ra, rel), os.path.join(rb, rel)
        ext = rel.rsplit(".", 1)[-1]
        if not os.path.exists(pb):
            print(f"{rel}: only in {ra}")
            differ += 1
            continue
        if ext == "html":
            continue
        if ext == "json":
            d = json_diff(strip_json(json.load(open(pa)), ra, rb), strip_json(json.load(open(pb)), rb, ra))
        elif ext == "h5":
            d = h5_diff(pa, pb, ra, rb)
        elif ext == "png":
            d = png_diff(pa, pb)
        else:
            d = None if header_stripped(pa, ra) == header_stripped(pb, rb) else "bytes differ"
        if d:
            print(f"{rel}: {d}")
            differ += 1
        else:
            same += 1
    print(f"{same} files the same, {differ} differ ({ra} against {rb})")
    return 0 if differ == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
