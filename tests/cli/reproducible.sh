# A short session chain run twice with the same inputs and seed gives the same bytes: phantom
# cloud -> cloud2mesh -> a small serpentine -> execute-scan on the simulated arm -> sync-frames ->
# compound. The second run has one core kept busy (scheduling must not matter). Files are compared
# byte for byte; the three JSON files that hold wall-clock times (docs/sessions.md lists the keys)
# are compared without those keys, and everything else in them, provenance included, exactly.
source "$(dirname "$0")/lib.sh"
PY=/usr/bin/python3
export SOURCE_DATE_EPOCH=1765584000

chain() {  # chain DIR: the same paths every run, so command lines in provenance match
  local d=$WORK/run
  rm -rf "$d" && mkdir -p "$d" || return 1
  "$BIN/phantom-sim" cloud -o "$d/cloud.pcd" --seed 3 -q &&
    "$BIN/cloud2mesh" "$d/cloud.pcd" -o "$d/mesh.ply" --report "$d/mesh.json" -q &&
    "$BIN/plan-sweep" -o "$d/path.json" -q serpentine "$d/mesh.ply" --region -0.04,0,-0.03,0.04,0.3,0.03 --speed 0.02 &&
    "$BIN/execute-scan" "$d/path.json" -o "$d/scan.h5" --summary "$d/scan.json" -q &&
    "$BIN/sync-frames" "$d/scan.h5" -o "$d/tracked.h5" --report "$d/sync.json" -q &&
    "$BIN/compound" "$d/tracked.h5" -o "$d/volume.mha" --mask auto --spacing 1 --interpolation linear \
      --compounding max --fill-holes --threads 2 --report "$d/compound.json" -q &&
    mv "$d" "$1"
}

chain "$WORK/a" && pass || fail "first run"
yes > /dev/null &
BUSY=$!
chain "$WORK/b" && pass || fail "second run, one core busy"
kill "$BUSY"; wait "$BUSY" 2>/dev/null

WALL_CLOCK="mesh.json path.json scan.json"
for f in cloud.pcd mesh.ply scan.h5 tracked.h5 volume.mha sync.json compound.json; do
  cmp -s "$WORK/a/$f" "$WORK/b/$f" && pass || fail "$f differs between two runs"
done
$PY - "$WORK/a" "$WORK/b" $WALL_CLOCK <<'PY' && pass || fail "the JSON files with wall-clock times differ elsewhere"
import json, os, sys
# The wall-clock keys of docs/sessions.md ("Reproducible"), and nothing else.
WALL = {"mesh.json": {"seconds", "stages.downsample_s", "stages.crop_s", "stages.normals_s", "stages.poisson_s",
                      "stages.prune_s", "stages.cleanup_s"},
        "path.json": {"planning_seconds"},
        "scan.json": {"wall_s", "real_time_factor"}}
def drop(j, keys):
    for k in keys:
        node, *rest = k.split(".")
        if rest: j.get(node, {}).pop(rest[0], None)
        else: j.pop(node, None)
    return j
a, b = sys.argv[1], sys.argv[2]
for name in sys.argv[3:]:
    ja, jb = (json.load(open(os.path.join(d, name))) for d in (a, b))
    assert drop(ja, WALL[name]) == drop(jb, WALL[name]), name
mesh = json.load(open(os.path.join(a, "mesh.json")))
scan = json.load(open(os.path.join(a, "scan.json")))
assert mesh["components"] == 1 and scan["completed"], (mesh["components"], scan.get("stop_reason"))
PY
finish
