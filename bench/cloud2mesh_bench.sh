#!/usr/bin/env bash
# cloud2mesh against Open3D's own Python pipeline (bench/cloud2mesh_open3d.py, the same stages and
# options) on the same clouds in the same run, quiet and with one core busy (`yes > /dev/null`),
# with each mesh's distance to the phantom's true skin (bench/mesh_to_truth.py).
#
# Usage: bench/cloud2mesh_bench.sh BIN_DIR OUT_DIR [BASE_BIN_DIR]
#   BIN_DIR       robus's build/bin (cloud2mesh, phantom-sim)
#   BASE_BIN_DIR  optional: an older build's bin, run beside it ("before")
#   REPEAT=n      runs per configuration (default 1; the table shows the median)
# Writes OUT_DIR/bench.json and prints a table. Say what else was running on the machine: the
# script measures wall-clock time and cannot know.
set -euo pipefail
BIN=$1; OUT=$2; BASE=${3:-}
REPEAT=${REPEAT:-1}
HERE=$(cd "$(dirname "$0")" && pwd)
PY=/usr/bin/python3
mkdir -p "$OUT"
"$BIN/phantom-sim" cloud -o "$OUT/phantom.pcd" --force -q                               # 640x480: 282k points
"$BIN/phantom-sim" cloud -o "$OUT/big.pcd" --width 664 --height 500 --force -q            # 304k points
"$BIN/phantom-sim" truth -o "$OUT/truth.json" --mesh "$OUT/skin.ply" --force -q
BUSY_PID=""
busy_on() { yes > /dev/null & BUSY_PID=$!; sleep 1; }
busy_off() { [ -n "$BUSY_PID" ] && kill "$BUSY_PID" && wait "$BUSY_PID" 2>/dev/null || true; BUSY_PID=""; }
trap busy_off EXIT
now() { date +%s%N; }
secs() { printf "%d.%03d" $((($2 - $1) / 1000000000)) $(((($2 - $1) / 1000000) % 1000)); }
rows=()
run() {  # run NAME CLOUD LOAD command...
  local name=$1 cloud=$2 load=$3; shift 3
  local mesh="$OUT/${name}_${cloud}_${load}.ply" t0 t1
  t0=$(now); "$@" "$OUT/$cloud.pcd" "$mesh" > "$OUT/${name}_${cloud}_${load}.out"; t1=$(now)
  local acc; acc=$($PY "$HERE/mesh_to_truth.py" "$mesh" "$OUT/skin.ply")
  rows+=("{\"impl\": \"$name\", \"cloud\": \"$cloud\", \"load\": \"$load\", \"seconds\": $(secs "$t0" "$t1"), \"truth\": $acc}")
  echo "$name $cloud $load $(secs "$t0" "$t1") s $acc" >&2
}
robus() { "$BIN/cloud2mesh" "$1" -o "$2" --force -q; }
base() { "$BASE/cloud2mesh" "$1" -o "$2" --force -q; }
open3d() { $PY "$HERE/cloud2mesh_open3d.py" "$1" "$2"; }
for load in quiet busy; do
  [ "$load" = busy ] && busy_on
  for i in $(seq "$REPEAT"); do
    for cloud in phantom big; do
      run robus "$cloud" "$load" robus
      run open3d "$cloud" "$load" open3d
      [ -n "$BASE" ] && run before "$cloud" "$load" base
    done
  done
  [ "$load" = busy ] && busy_off
done
printf '%s\n' "${rows[@]}" | $PY -c '
import json, sys, statistics
rows = [json.loads(l) for l in sys.stdin]
json.dump(rows, open(sys.argv[1], "w"), indent=1)
keys = sorted({(r["cloud"], r["load"]) for r in rows})
print("| cloud | load | impl | seconds (median) | mean mm | p95 mm | / open3d same load | / own quiet |")
print("|---|---|---|---|---|---|---|---|")
quiet = {}
for r in rows:
    if r["load"] == "quiet": quiet.setdefault((r["cloud"], r["impl"]), []).append(r["seconds"])
for c, l in keys:
    med = {}
    for impl in ["before", "robus", "open3d"]:
        rs = [r for r in rows if r["cloud"] == c and r["load"] == l and r["impl"] == impl]
        if rs: med[impl] = (statistics.median(r["seconds"] for r in rs), rs[-1]["truth"])
    for impl, (s, t) in med.items():
        q = statistics.median(quiet[(c, impl)]) if (c, impl) in quiet else float("nan")
        m, p, o = t["mean_mm"], t["p95_mm"], med["open3d"][0]
        print(f"| {c} | {l} | {impl} | {s:.2f} | {m:.3f} | {p:.3f} | {s / o:.2f} | {s / q:.2f} |")
' "$OUT/bench.json"
