#!/usr/bin/env bash
# compound's peak memory per output voxel (issue 19): runs compound under /usr/bin/time -v and
# reports the peak resident set, the volume's voxel count, bytes per voxel, the tracked frames'
# size (the "frame set", N x H x W bytes) and bytes per voxel beyond one frame set, with the
# SHA-256 of the voxels (the header's provenance left out) so that runs of two builds can be
# checked to give the same volume bit for bit.
# Default case: the demo's freehand exam into the liver at 0.5 mm over the frames' whole
# bounding box (578 x 584 x 763 voxels), MAX, linear, footprint mask, stick hole filling.
# Usage: scripts/bench-compound-memory.sh [BIN_DIR] [TRACKED.h5] [compound options ...]
#   e.g. scripts/bench-compound-memory.sh build/bin out/extras/freehand-tracked.h5
#        scripts/bench-compound-memory.sh build/bin out/extras/freehand-tracked.h5 --extent 30,50,-10,110,130,70
set -euo pipefail
BIN=${1:-build/bin}
INPUT=${2:-out/extras/freehand-tracked.h5}
shift $(( $# > 2 ? 2 : $# ))
OPTIONS=("$@")
[ ${#OPTIONS[@]} -gt 0 ] || OPTIONS=(--mask auto --spacing 0.5 --interpolation linear --compounding max --fill-holes --threads 2)
[ -f "$INPUT" ] || { echo "bench-compound-memory: $INPUT: no such file (run the demo first, or give a tracked session)" >&2; exit 2; }
WORK=$(mktemp -d)
trap 'rm -rf "$WORK"' EXIT
/usr/bin/time -v "$BIN/compound" "$INPUT" -o "$WORK/volume.mha" --report "$WORK/report.json" --force --quiet "${OPTIONS[@]}" \
  2> "$WORK/time.txt" || { cat "$WORK/time.txt" >&2; exit 1; }
FRAMES=$(h5dump -H -d /streams/ultrasound/frames "$INPUT" 2>/dev/null | sed -n 's/.*DATASPACE  SIMPLE { ( \([0-9, ]*\) ).*/\1/p' | head -1)
/usr/bin/python3 - "$WORK" "$FRAMES" "$INPUT" "${OPTIONS[*]}" <<'PY'
import hashlib, json, re, sys, zlib
work, frames, source, options = sys.argv[1:5]
time = open(f"{work}/time.txt").read()
peak = int(re.search(r"Maximum resident set size \(kbytes\): (\d+)", time).group(1)) * 1024
wall = re.search(r"Elapsed \(wall clock\) time \(h:mm:ss or m:ss\): (\S+)", time).group(1)
report = json.load(open(f"{work}/report.json"))
nx, ny, nz = report["size"]
voxels = nx * ny * nz
frame_set = 1
for d in (frames or "0").split(","):
    frame_set *= int(d)
data = open(f"{work}/volume.mha", "rb").read()
marker = b"ElementDataFile = LOCAL\n"
start = data.index(marker) + len(marker)
header = data[:start].decode()
raw = zlib.decompress(data[start:]) if "CompressedData = True" in header else data[start:]
print(f"input              {source}")
print(f"options            {options}")
print(f"volume             {nx} x {ny} x {nz} = {voxels} voxels ({voxels / 1e6:.1f} MB of 8-bit voxels)")
print(f"frame set          {frames or '?'} = {frame_set / 1e6:.1f} MB")
print(f"peak RSS           {peak / 1e6:.1f} MB   (wall {wall})")
print(f"bytes per voxel    {peak / voxels:.2f}   beyond one frame set: {(peak - frame_set) / voxels:.2f}")
print(f"voxels sha256      {hashlib.sha256(raw).hexdigest()}")
PY
