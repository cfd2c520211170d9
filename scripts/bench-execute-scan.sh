#!/usr/bin/env bash
# Timed CLI run: the whole simulated scan loop (MuJoCo arm at 1 kHz, tissue contact, F/T, the
# unified controller, B-mode images at 7 Hz, recording) on the transverse serpentine of the
# demo, against the arm's own clock (goal: at least 10x faster than real time).
# Usage: scripts/bench-execute-scan.sh [BIN_DIR] [PATH.json]   (default build/bin, out/demo/transverse.json)
set -euo pipefail
bin="${1:-build/bin}"
path="${2:-out/demo/transverse.json}"
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
for images in "" "--no-images"; do
  start=$(date +%s.%N)
  "$bin/execute-scan" "$path" -o "$tmp/scan.h5" --summary "$tmp/s.json" --record-rate 100 --force -q $images
  end=$(date +%s.%N)
  /usr/bin/python3 - "$tmp/s.json" "$start" "$end" "${images:-with images}" <<'PY'
import json, sys
s = json.load(open(sys.argv[1]))
wall = float(sys.argv[3]) - float(sys.argv[2])
print("execute-scan (%s): %.1f s of arm time, %d cycles, %d images; loop %.2f s wall = %.1fx real time; "
      "whole command %.2f s = %.1fx" % (sys.argv[4], s["duration_s"], s["cycles"], s["images"], s["wall_s"],
                                        s["real_time_factor"], wall, s["duration_s"] / wall))
PY
done
