# scan-report on two small sessions made by the tools (an autonomous one: a phantom skin mesh, the
# excerpt path executed, the ribs fixture, a lesion report; a replay one: a short exam and its
# POD), then the page in headless Chromium: no console output, every section there, the self-check
# (the page's own: sections, script errors, the 3D view drew) ok. A replay-only session names what
# it lacks and exits 0; bad input exits 2 naming the file and leaves no output.
source "$(dirname "$0")/lib.sh"
R="$BIN/scan-report"
EX="$SRC/examples"
PY=/usr/bin/python3
CHROMIUM=${CHROMIUM:-/usr/bin/chromium}
[ -x "$CHROMIUM" ] || { echo "FAIL: $CHROMIUM is missing (scripts/install-deps.sh installs Debian's chromium)"; exit 1; }

# --- the autonomous session ------------------------------------------------------------------------
A="$WORK/autonomous"
mkdir -p "$A"
"$BIN/phantom-sim" truth -o "$A/truth.json" --mesh "$A/mesh.ply" -q && pass || fail "phantom truth and skin mesh"
cp "$EX/paths/transverse-excerpt.json" "$A/soft-tissue.json"
cp "$EX/ribs/demo-ribs.json" "$A/ribs.json"
cp "$SRC/docs/ribs-bisect.png" "$A/ribs.png"
cp "$SRC/docs/lesion-mpr.png" "$A/scan-soft-tissue-lesion.png"
"$BIN/execute-scan" "$A/soft-tissue.json" -o "$A/scan-soft-tissue.h5" --summary "$A/scan-soft-tissue.json" \
  --record-rate 200 --no-images -q && pass || fail "the excerpt scan"
$PY - "$A/scan-soft-tissue-lesion.json" <<'PY'
import json, sys
prov = {"tool": "segment-lesion", "version": "0", "command_line": "fixture", "created_utc": "2026-01-01T00:00:00Z"}
json.dump({"input": "v.mha", "seed_mm": [0, 0, 0], "imaged": True, "voxels": 900, "mask_volume_cm3": 3.9, "bbox_volume_cm3": 6.2,
           "equivalent_diameter_mm": 19.5, "centroid_mm": [0, 0, 0], "touches_roi_boundary": False, "provenance": prov},
          open(sys.argv[1], "w"))
PY
"$R" "$A" -o "$WORK/a.html" -q && pass || fail "report of the autonomous session"
[ -f "$A/report.json" ] && pass || fail "report.json is written into the session directory by default"
$PY - "$A/report.json" "$A/scan-soft-tissue.json" "$A/scan-soft-tissue.h5" <<'PY' && pass || fail "autonomous figures"
import json, sys, math, h5py, numpy as np
r, s = json.load(open(sys.argv[1])), json.load(open(sys.argv[2]))
fig = {(f["name"], f["subject"], f["component"]): f for f in r["figures"]}
for k, axis in enumerate("xyz"):
    f = fig[("force_error_mean_N", "soft-tissue", axis)]
    assert f["value"] == s["force_error_mean_N"][k] and f["source"] == "scan-soft-tissue.json", f
    p = fig[("position_error_mean_m", "soft-tissue", axis)]
    assert p["value"] == s["position_error_mean_m"][k], p
assert [fig[("force_error_mean_N", "soft-tissue", a)]["paper"] for a in "xyz"] == [0.26, 1.22, 0.14]
assert fig[("lesion_volume_cm3", "soft-tissue", None)]["value"] == 6.2
assert fig[("lesion_volume_cm3", "soft-tissue", None)]["paper"] == 6.43
assert r["experiments"] == ["autonomous"], r["experiments"]
missing = {m["file"] for m in r["missing"]}
assert "scan-under-rib.h5" in missing and "rib-error.json" in missing and "mesh.ply" not in missing, missing
assert r["display"]["mesh"]["shown_triangles"] <= 20000 < r["display"]["mesh"]["source_triangles"], r["display"]
# The recorded per-sample errors average to about the summary's means (200 Hz of the 1 kHz cycles).
f = h5py.File(sys.argv[3], "r")
for ch, key in (("position_error", "position_error_mean_m"), ("force_error", "force_error_mean_N")):
    e = f["streams/commands/" + ch][:]
    m = np.nanmean(np.abs(e), axis=0)
    for k in range(3):
        assert abs(m[k] - s[key][k]) <= 0.1 * s[key][k] + 1e-4, (ch, m, s[key])
PY

# --- the replay session, replay stage missing -------------------------------------------------------
P="$WORK/replay"
mkdir -p "$P"
cp "$EX/session_small.h5" "$P/freehand.h5"
"$BIN/pod-extract" "$P/freehand.h5" -o "$P/pod.h5" --summary "$P/pod.json" -q && pass || fail "pod-extract"
# compare-sessions' own output (the exam against itself: every matching image at distance 0).
"$BIN/compare-sessions" "$P/freehand.h5" "$P/freehand.h5" --at frame=0 --at frame=5 -o "$P/compare.json" \
  --figure "$P/compare.png" -q && pass || fail "compare-sessions"
err=$("$R" "$P" -o "$WORK/p.html" --json "$WORK/p.json" 2>&1 >/dev/null) && pass || fail "a partial session exits 0: $err"
grep -q "missing replay.h5" <<<"$err" && grep -qF "make -f Makefile.pipeline OUT=$WORK $P/trim.json" <<<"$err" && pass \
  || fail "stderr names the missing files and how to make them: $err"
[ ! -e "$P/report.json" ] && [ -f "$WORK/p.json" ] && pass || fail "--json puts report.json elsewhere"
$PY - "$WORK/p.json" <<'PY' && pass || fail "replay figures"
import json, sys
r = json.load(open(sys.argv[1]))
fig = {(f["name"], f["subject"], f["component"]): f for f in r["figures"]}
assert fig[("sigma_mean_N", "freehand", "sigma1")]["paper"] == 13.90
missing = {m["file"] for m in r["missing"]}
assert {"trimmed.h5", "trim.json", "replay.h5", "replay.json"} <= missing, missing
assert "compare.json" not in missing
red = [f for f in r["figures"] if f["name"] == "replay_dhash_reduction_pct"]
assert [f["subject"] for f in red] == ["frame=0", "frame=5"] and all(f["value"] == 100.0 for f in red), red
assert all(f["paper"] is None for f in red), red
assert r["display"]["plots"] and all(p["shown"] <= 1500 for p in r["display"]["plots"]), r["display"]
PY
grep -q '<li><code>replay.h5</code> &mdash; ' "$WORK/p.html" && pass || fail "the page says replay.h5 is missing"

# --- the pages in headless Chromium ------------------------------------------------------------------
check_page() {  # check_page PAGE.html NAME WANT_VIEW
  local page=$1 name=$2 want_view=$3
  timeout 120 "$CHROMIUM" --headless --no-sandbox --disable-gpu --enable-logging=stderr --v=0 \
    --virtual-time-budget=10000 --dump-dom "file://$page" >"$WORK/$name.dom" 2>"$WORK/$name.log"
  [ -s "$WORK/$name.dom" ] && pass || { fail "$name: chromium gave no DOM: $(tail -5 "$WORK/$name.log")"; return; }
  if grep -q "CONSOLE" "$WORK/$name.log"; then fail "$name: console output: $(grep CONSOLE "$WORK/$name.log")"; else pass; fi
  grep -q 'id="selfcheck" data-status="ok"' "$WORK/$name.dom" && pass \
    || fail "$name: self-check: $(grep -o 'id="selfcheck"[^<]*' "$WORK/$name.dom")"
  for id in figures pod tracking forces ribs mesh3d volumes dhash provenance missing; do
    grep -q "<section class=\"rs\" id=\"$id\"" "$WORK/$name.dom" || fail "$name: section #$id absent"
  done
  if [ "$want_view" = yes ]; then
    $PY - "$WORK/$name.dom" <<'PY' && pass || fail "$name: the 3D view did not draw"
import re, sys
m = re.search(r'id="selfcheck" data-status="ok" data-view="([0-9.]+)"', open(sys.argv[1]).read())
assert m and float(m.group(1)) > 0.05, m and m.group(1)
PY
  fi
}
check_page "$WORK/a.html" autonomous yes
check_page "$WORK/p.html" replay no
# The self-check can fail: a script error on the page, a section gone.
sed 's|</body>|<script>null.x;</script></body>|' "$WORK/a.html" >"$WORK/broken.html"
sed 's|id="dhash"|id="gone"|' "$WORK/a.html" >"$WORK/broken2.html"
for b in broken broken2; do
  timeout 120 "$CHROMIUM" --headless --no-sandbox --disable-gpu --virtual-time-budget=10000 --dump-dom \
    "file://$WORK/$b.html" 2>/dev/null >"$WORK/$b.dom"
  grep -q 'id="selfcheck" data-status="fail"' "$WORK/$b.dom" && pass || fail "$b page passed its self-check"
done

# --- bad input --------------------------------------------------------------------------------------
expect_exit 2 "$WORK/x.html" "does not exist" -- "$R" "$WORK/nowhere" -o "$WORK/x.html"
mkdir -p "$WORK/empty" && touch "$WORK/empty/notes.txt"
expect_exit 2 "$WORK/x.html" "holds no file of a robus session" -- "$R" "$WORK/empty" -o "$WORK/x.html"
mkdir -p "$WORK/bad" && echo '{"format": "robus-scan-summary"}' >"$WORK/bad/replay.json"
expect_exit 2 "$WORK/x.html" "$WORK/bad/replay.json" -- "$R" "$WORK/bad" -o "$WORK/x.html"
[ ! -e "$WORK/bad/report.json" ] && pass || fail "a malformed session left report.json behind"
printf 'not a png' >"$WORK/bad2.png"; mkdir -p "$WORK/bad2" && cp "$WORK/bad2.png" "$WORK/bad2/ribs.png"
expect_exit 2 "$WORK/x.html" "ribs.png: is not a PNG" -- "$R" "$WORK/bad2" -o "$WORK/x.html"
expect_exit 2 "" "exists" -- "$R" "$A" -o "$WORK/a.html"
finish
