#!/usr/bin/env bash
# Timed CLI run: cloud2mesh on a ~300k-point phantom-sim stereo cloud (goal: at most 10 s).
# Usage: scripts/bench-cloud2mesh.sh [BIN_DIR]   (default build/bin)
set -euo pipefail
bin="${1:-build/bin}"
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
"$bin/phantom-sim" cloud -o "$tmp/cloud.pcd" --width 700 --height 520 -q
points=$(grep -a '^POINTS' "$tmp/cloud.pcd" | awk '{print $2}')
start=$(date +%s.%N)
"$bin/cloud2mesh" "$tmp/cloud.pcd" -o "$tmp/mesh.ply" --report "$tmp/report.json" -q
end=$(date +%s.%N)
/usr/bin/python3 - "$tmp/report.json" "$points" "$start" "$end" <<'PY'
import json, sys
r = json.load(open(sys.argv[1]))
wall = float(sys.argv[4]) - float(sys.argv[3])
print("cloud2mesh: %s points -> %d vertices, %d triangles; wall %.2f s (tool's own %.2f s)"
      % (sys.argv[2], r["vertices"], r["triangles"], wall, r["seconds"]))
for k, v in r["stages"].items():
    if k.endswith("_s"):
        print("  %-12s %.3f s" % (k, v))
PY
