#!/usr/bin/python3
"""Compare two output directories of the pipeline (e.g. the demo before and after a change) file
by file, leaving out what is meant to differ: provenance (tool, command line, time), wall-clock
times and real-time factors. JSON is compared value by value, HDF5 sessions dataset by dataset
and attribute by attribute (h5py), anything else byte for byte (text files without their
provenance/comment lines). Prints one line per file and a count; exit 1 if any file differs.
    scripts/compare-outputs.py out/before out/after [--only '*.json'] [--ignore KEY]...
The two directories' own paths (as given and absolute) are read as the same place (a file naming
out/before/x.h5 equals one naming out/after/x.h5). Subfolders are compared too (the sessions of
Makefile.pipeline: replay/, autonomous/, extras/); --only matches the file name. --ignore KEY leaves a JSON key out everywhere (also inside the
JSON metadata of sessions), e.g. a configuration section that a change adds on purpose.
"""
import argparse
import fnmatch
import json
import math
import os
import re
import sys

VOLATILE_KEYS = {"provenance", "wall_s", "real_time_factor", "elapsed_s", "stage_seconds", "timing_s", "seconds"}


TIMESTAMP = re.compile(rb"\d{4}-\d\d-\d\dT\d\d:\d\d:\d\d(\.\d+)?Z")
PLACES = []  # (path, placeholder): each directory's own path
IGNORED = set()


def same_place(text):
    for path, mark in PLACES:
        text = text.replace(path, mark)
    return text


def strip(value, parent=""):
    if isinstance(value, dict):
        # cloud2mesh's "stages" are wall-clock times; a report's html_bytes counts the path strings.
        return {k: strip(v, k) for k, v in value.items()
                if k not in VOLATILE_KEYS and k not in IGNORED and not k.endswith(("_wall_s", "_seconds"))
                and not (parent == "stages" and k.endswith("_s")) and k != "html_bytes"}
    if isinstance(value, list):
        return [strip(v, parent) for v in value]
    if isinstance(value, str):
        return same_place(value)
    return value


def first_difference(a, b, path="$"):
    if type(a) != type(b):
        return f"{path}: {a!r} vs {b!r}"
    if isinstance(a, dict):
        for k in sorted(set(a) | set(b)):
            if k not in a or k not in b:
                return f"{path}.{k}: only in {'after' if k not in a else 'before'}"
            d = first_difference(a[k], b[k], f"{path}.{k}")
            if d:
                return d
        return None
    if isinstance(a, list):
        if len(a) != len(b):
            return f"{path}: {len(a)} vs {len(b)} items"
        for i, (x, y) in enumerate(zip(a, b)):
            d = first_difference(x, y, f"{path}[{i}]")
            if d:
                return d
        return None
    if isinstance(a, float) and math.isnan(a) and math.isnan(b):
        return None
    return None if a == b else f"{path}: {a!r} vs {b!r}"


def compare_json(pa, pb):
    with open(pa) as fa, open(pb) as fb:
        return first_difference(strip(json.load(fa)), strip(json.load(fb)))


def compare_h5(pa, pb):
    import h5py
    import numpy as np

    with h5py.File(pa, "r") as fa, h5py.File(pb, "r") as fb:
        names_a, names_b = [], []
        fa.visit(names_a.append)
        fb.visit(names_b.append)
        if sorted(names_a) != sorted(names_b):
            return f"objects differ: {sorted(set(names_a) ^ set(names_b))[:5]}"
        for name in [""] + sorted(names_a):
            oa, ob = (fa[name], fb[name]) if name else (fa, fb)
            keys = (set(oa.attrs) | set(ob.attrs)) - {"provenance"}
            for k in sorted(keys):
                if k not in oa.attrs or k not in ob.attrs:
                    return f"/{name} attribute {k}: only in one"
                va, vb = oa.attrs[k], ob.attrs[k]
                if isinstance(va, str) and isinstance(vb, str):
                    va, vb = same_place(va), same_place(vb)
                if not np.array_equal(np.asarray(va), np.asarray(vb)):
                    return f"/{name} attribute {k} differs"
            if isinstance(oa, h5py.Dataset):
                va, vb = oa[()], ob[()]
                if isinstance(va, bytes) and name.startswith("metadata"):
                    try:
                        d = first_difference(strip(json.loads(va)), strip(json.loads(vb)), f"/{name}")
                        if d:
                            return d
                        continue
                    except ValueError:
                        pass
                if not np.array_equal(np.asarray(va), np.asarray(vb), equal_nan=np.asarray(va).dtype.kind == "f"):
                    return f"/{name} differs"
    return None


def compare_bytes(pa, pb):
    with open(pa, "rb") as fa, open(pb, "rb") as fb:
        a, b = fa.read(), fb.read()
    if a == b:
        return None
    for path, mark in PLACES:
        a, b = a.replace(path.encode(), mark.encode()), b.replace(path.encode(), mark.encode())
    # creation times in headers (MetaImage RobusCreated, PLY provenance comments)
    a, b = TIMESTAMP.sub(b"<TIME>", a), TIMESTAMP.sub(b"<TIME>", b)
    if a == b:
        return None
    try:
        keep = lambda t: [l for l in t.decode().splitlines() if "provenance" not in l.lower() and not l.startswith(("comment", "#"))]
        if keep(a) == keep(b):
            return None
    except UnicodeDecodeError:
        pass
    return f"bytes differ ({len(a)} vs {len(b)})"


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("before")
    ap.add_argument("after")
    ap.add_argument("--only", default="*", help="glob of file names to compare")
    ap.add_argument("--ignore", action="append", default=[], help="a JSON key to leave out (repeatable)")
    a = ap.parse_args()
    IGNORED.update(a.ignore)
    # Longest first: an absolute path holds the relative one.
    places = {os.path.abspath(a.before), os.path.abspath(a.after), os.path.normpath(a.before), os.path.normpath(a.after)}
    PLACES.extend((p, "<DIR>") for p in sorted(places, key=len, reverse=True))
    same = differ = missing = 0
    names = sorted(os.path.relpath(os.path.join(d, f), a.before) for d, _, fs in os.walk(a.before) for f in fs)
    for name in names:
        pa, pb = os.path.join(a.before, name), os.path.join(a.after, name)
        if not os.path.isfile(pa) or not fnmatch.fnmatch(os.path.basename(name), a.only):
            continue
        if not os.path.exists(pb):
            print(f"missing  {name}")
            missing += 1
            continue
        ext = name.rsplit(".", 1)[-1]
        try:
            d = compare_json(pa, pb) if ext == "json" else compare_h5(pa, pb) if ext == "h5" else compare_bytes(pa, pb)
        except Exception as e:  # a file that cannot be read the same way is a difference
            d = f"cannot compare: {e}"
        if d:
            print(f"DIFFERS  {name}: {d}")
            differ += 1
        else:
            print(f"same     {name}")
            same += 1
    print(f"{same} same, {differ} differ, {missing} missing")
    return 1 if differ or missing else 0


if __name__ == "__main__":
    sys.exit(main())
