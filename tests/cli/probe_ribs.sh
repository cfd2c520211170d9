# probe-ribs on the simulated arm: the sagittal sweep planned on the phantom's true skin, the
# bisecting search, its error against the true costal margin, the map, and bad input.
source "$(dirname "$0")/lib.sh"
P="$BIN/probe-ribs"

"$BIN/phantom-sim" truth -o "$WORK/truth.json" --mesh "$WORK/skin.ply" --quiet && pass || fail "truth"
"$BIN/plan-sweep" serpentine "$WORK/skin.ply" --axis sagittal --width 0.035 --region=-0.3,0,-0.15,0.3,0.5,0.15 \
  --u-lat 1,0,0 -o "$WORK/sagittal.json" --quiet && pass || fail "sagittal plan"

"$P" "$WORK/skin.ply" "$WORK/sagittal.json" --strategy bisect -o "$WORK/ribs.json" --map "$WORK/map.png" --quiet \
  && pass || fail "probe-ribs bisect"
"$BIN/phantom-sim" rib-error "$WORK/ribs.json" -o "$WORK/err.json" --quiet && pass || fail "rib-error"
/usr/bin/python3 - "$WORK/ribs.json" "$WORK/err.json" "$WORK/map.png" <<'PY' && pass || fail "RIBS.json and its error"
import json, sys
r, e = json.load(open(sys.argv[1])), json.load(open(sys.argv[2]))
assert r["format"] == "robus-ribs" and r["strategy"] == "bisect", r["strategy"]
assert r["provenance"]["tool"] == "probe-ribs"
assert 10 <= r["probe_count"] <= 40, r["probe_count"]
assert r["probe_count"] == len(r["measurements"])
assert abs(r["k_rib_N_per_m"] - 6000) < 600, r["k_rib_N_per_m"]  # the sternum through a 10 mm tip
soft = [m["stiffness_N_per_m"] for m in r["measurements"] if m["class"] == "soft" and m["stiffness_N_per_m"] < 2000]
assert soft and sorted(soft)[len(soft) // 2] < 1200 and min(soft) > 700, soft  # soft tissue ~870-1100 N/m
n = len(r["boundary"]["left"]) + len(r["boundary"]["right"])
assert n >= 1 and e["boundary_point_count"] == n, n
assert e["mean_abs_error_m"] <= 0.003, e["mean_abs_error_m"]
assert r["probing_time_s"] > 0
assert open(sys.argv[3], "rb").read(8) == b"\x89PNG\r\n\x1a\n"
print("bisect: %d touches, %d boundary points, mean error %.2f mm" % (r["probe_count"], n, 1e3 * e["mean_abs_error_m"]))
PY

# Bad input: exit 2, named file, nothing written.
echo '{"format": "robus-path"}' >"$WORK/bad.json"
expect_exit 2 "$WORK/x.json" "bad.json" -- "$P" "$WORK/skin.ply" "$WORK/bad.json" -o "$WORK/x.json"
expect_exit 2 "$WORK/x.json" "nothere.ply" -- "$P" "$WORK/nothere.ply" "$WORK/sagittal.json" -o "$WORK/x.json"
expect_exit 2 "$WORK/x.json" "--arm" -- "$P" "$WORK/skin.ply" "$WORK/sagittal.json" --arm redis -o "$WORK/x.json"
expect_exit 2 "$WORK/x.json" "ratio" -- "$P" "$WORK/skin.ply" "$WORK/sagittal.json" --ratio 2 -o "$WORK/x.json"
expect_exit 2 "" "exists" -- "$P" "$WORK/skin.ply" "$WORK/sagittal.json" -o "$WORK/ribs.json"
echo '{"format": "robus-ribs"}' >"$WORK/badribs.json"
expect_exit 2 "$WORK/y.json" "badribs.json" -- "$BIN/phantom-sim" rib-error "$WORK/badribs.json" -o "$WORK/y.json"
"$P" --help | grep -q -- "--strategy" && pass || fail "--help"
"$P" --version | grep -q "probe-ribs" && pass || fail "--version"
finish
