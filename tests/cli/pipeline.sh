#!/usr/bin/env bash
# Makefile.pipeline's dependency graph, with stand-in tools that write their outputs in an
# instant: the session layout of docs/sessions.md, a finished session re-run does nothing,
# touching the mesh re-plans without re-meshing, -j2 runs two seeds side by side into their own
# directories with the files of one-at-a-time runs, and a failing stage leaves no output.
source "$(dirname "$0")/lib.sh" "$@"

# The stand-in: logs "tool first-positional seed" and writes every file named by an output option; scan-report
# also writes SESSION_DIR/report.json, arm-sim its ready file. Every file holds the tool, the
# seed and its arguments with the session root replaced, so two roots can be compared.
FAKE=$WORK/bin
mkdir -p "$FAKE"
cat >"$FAKE/stand-in" <<'EOF'
#!/usr/bin/env bash
tool=$(basename "$0")
seed=; prev=; outs=(); first=
for a in "$@"; do
  case "$prev" in
    -o|--summary|--report|--map|--preview|--mesh|--mpr|--heatmap|--picture|--figure|--yaml) outs+=("$a") ;;
    --right|--rig) [ "$tool" = phantom-sim ] && [ "$first" = stereo-pair ] && outs+=("$a") ;;   # outputs of stereo-pair only
    --session) [ "$tool" = phantom-sim ] && outs+=("$a") ;;   # hand-eye-views writes it; hand-eye reads it
    --seed) seed=$a ;;
  esac
  [ -z "$first" ] && [ "${a#-}" = "$a" ] && first=$a
  prev=$a
done
[ -n "${FAIL_TOOL:-}" ] && [ "$tool" = "$FAIL_TOOL" ] && { echo "$tool: failing on purpose" >&2; exit 1; }
echo "$tool ${first##*/} $seed" >>"$STAND_IN_LOG"
[ "$tool" = scan-report ] && outs+=("$first/report.json")
body="$tool seed=$seed ${*//$STAND_IN_ROOT/ROOT}"
for o in "${outs[@]}"; do
  if [ "$tool" = arm-sim ]; then echo '{"igtl_port": 0}' >"$o"; else echo "$body" >"$o"; fi
done
[ "$tool" = arm-sim ] && exec sleep 30
exit 0
EOF
chmod +x "$FAKE/stand-in"
for t in phantom-sim cloud2mesh plan-sweep probe-ribs execute-scan trim-scan pod-extract compare-sessions \
         sync-frames compound segment-lesion shadow-fraction rib-clearance scan-report dhash-compare \
         record-freehand arm-sim stereo-calibrate stereo-cloud hand-eye register-camera; do
  ln -s stand-in "$FAKE/$t"
done

run_make() {  # run_make ROOT [make arguments...]
  local root=$1; shift
  STAND_IN_ROOT=$root make -s -C "$SRC" -f Makefile.pipeline BIN="$FAKE" OUT="$root" "$@"
}
export STAND_IN_LOG=$WORK/log

# 1. The demo: every file of the layout (docs/sessions.md) is made, each tool once per file set.
D=$WORK/demo
: >"$STAND_IN_LOG"
run_make "$D" demo >"$WORK/demo.out" 2>&1 && pass || fail "demo with stand-ins: $(cat "$WORK/demo.out")"
for f in replay/freehand.h5 replay/pod.h5 replay/pod.json replay/trimmed.h5 replay/trim.json replay/replay.h5 \
         replay/replay.json replay/compare.json replay/compare.png replay/replay-tracked.h5 replay/replay-sync.json \
         replay/replay-volume.mha replay/replay-compound.json replay/replay-lesion.mha replay/replay-lesion.json \
         replay/replay-lesion.png replay/report.json replay/report.html \
         autonomous/truth.json autonomous/skin.ply autonomous/cloud.pcd autonomous/mesh.ply autonomous/mesh-report.json \
         autonomous/sagittal.json autonomous/sagittal.png autonomous/ribs.json autonomous/ribs.png \
         autonomous/rib-error.json autonomous/under-rib.json autonomous/under-rib.png autonomous/soft-tissue.json \
         autonomous/soft-tissue.png autonomous/scan-under-rib.h5 autonomous/scan-under-rib.json \
         autonomous/scan-soft-tissue.h5 autonomous/scan-soft-tissue.json autonomous/shadow-under-rib.json \
         autonomous/shadow-soft-tissue.json autonomous/soft-tissue-clearance.json \
         autonomous/scan-under-rib-lesion.json autonomous/scan-soft-tissue-lesion.png \
         autonomous/scan-soft-tissue-volume.mha autonomous/report.json autonomous/report.html \
         autonomous/mesh-error.json autonomous/stereo/boards.json autonomous/stereo/calibration.json \
         autonomous/stereo/calibration.yaml autonomous/stereo/left.png autonomous/stereo/right.png autonomous/stereo/rig.json \
         autonomous/stereo/hand-eye-views.json autonomous/stereo/hand-eye.json autonomous/stereo/registration.json \
         autonomous/stereo/cloud-camera.pcd autonomous/stereo/stereo-error.json \
         extras/rib-error-paper.json extras/scan-redis-transverse.json extras/freehand-lesion.json extras/nwire.mha \
         extras/stereo/hand-eye.json extras/stereo/opencv-calibration.json extras/stereo/cloud-fused.pcd \
         extras/stereo/stereo-error-fused.json extras/stereo/arm.h5 extras/stereo/hand-eye-session.json \
         extras/stereo/seq/left_1.png extras/stereo/seq/right_5.png; do
  [ -s "$D/$f" ] && pass || fail "demo did not make $f"
done
# The layout document lists every file the sessions hold (stereo/NAME for the stereo front end's).
for f in $(cd "$D" && find replay autonomous -type f | sed 's|^[^/]*/||'); do
  pattern=$(sed -E 's/^scan-(under-rib|soft-tissue)/scan-SWEEP/; s/^shadow-(under-rib|soft-tissue)/shadow-SWEEP/' <<<"$f")
  grep -qF "\`$pattern\`" "$SRC/docs/sessions.md" && pass || fail "docs/sessions.md does not list $f"
done
[ "$(grep -c '^cloud2mesh' "$STAND_IN_LOG")" = 1 ] && pass || fail "cloud2mesh ran $(grep -c '^cloud2mesh' "$STAND_IN_LOG") times"
[ "$(grep -c '^execute-scan' "$STAND_IN_LOG")" = 7 ] && pass \
  || fail "execute-scan ran $(grep -c '^execute-scan' "$STAND_IN_LOG") times, expected 7 (replay, 2 sweeps, 4 in the extras)"
grep -q "execute-scan.*--replay ROOT/replay/trimmed.h5" "$D/replay/replay.json" && pass || fail "the replay does not replay the trimmed exam"
grep -q "seed=1" "$D/autonomous/scan-under-rib.json" && pass || fail "execute-scan without the session's seed"
grep -q -- "--fan-deg 30 " "$D/autonomous/soft-tissue.json" && pass || fail "the soft-tissue sweep is planned without its fans"
# The session's cloud comes from the rig's images, put in the phantom frame by the session's own registration
# (hand-eye eye-to-hand, then register-camera), not by the rig's truth; the extras do not redo the stereo front end.
grep -q "^stereo-cloud seed= ROOT/autonomous/stereo/left.png .*--transform ROOT/autonomous/stereo/registration.json" \
  "$D/autonomous/cloud.pcd" && pass || fail "the session's cloud is not the registered stereo cloud: $(cat "$D/autonomous/cloud.pcd")"
grep -q -- "--setup eye-to-hand" "$D/autonomous/stereo/hand-eye-views.json" && grep -q -- "--setup eye-to-hand" "$D/autonomous/stereo/hand-eye.json" \
  && pass || fail "the session's hand-eye is not eye-to-hand"
grep -q "^register-camera seed= ROOT/autonomous/stereo/hand-eye.json .*--truth ROOT/autonomous/stereo/rig.json" \
  "$D/autonomous/stereo/registration.json" && pass || fail "the registration is not from the session's hand-eye"
! grep -q -- "--transform ROOT/autonomous/stereo/rig.json" "$D/autonomous/cloud.pcd" && pass || fail "the session's cloud uses the rig's truth"
[ "$(grep -c '^stereo-calibrate' "$STAND_IN_LOG")" = 2 ] && [ "$(grep -c '^stereo-cloud' "$STAND_IN_LOG")" = 3 ] && pass \
  || fail "stereo-calibrate ran $(grep -c '^stereo-calibrate' "$STAND_IN_LOG") times, stereo-cloud $(grep -c '^stereo-cloud' "$STAND_IN_LOG") (expected 2 and 3: the rig and OpenCV's pairs; the session's cloud, the camera-frame one and the fused sequence)"
! grep -q "^phantom-sim cloud" "$STAND_IN_LOG" && ! grep -q "phantom-sim cloud" "$D/autonomous/cloud.pcd" && pass \
  || fail "the stereo session made the depth camera's cloud"
grep -q "^phantom-sim mesh-error" "$STAND_IN_LOG" && grep -q "mesh-error" "$D/autonomous/mesh-error.json" && pass \
  || fail "the mesh is not compared with the true skin"

# 2. A finished session re-run does nothing: no tool runs, make -q agrees.
: >"$STAND_IN_LOG"
run_make "$D" demo >/dev/null 2>&1
[ ! -s "$STAND_IN_LOG" ] && pass || fail "a finished demo re-ran: $(tr '\n' ' ' <"$STAND_IN_LOG")"
run_make "$D" -q replay autonomous extras && pass || fail "make -q says the finished demo is out of date"

# 3. Touching the mesh re-plans (and what follows), but does not re-mesh the cloud.
sleep 1
touch "$D/autonomous/mesh.ply"
: >"$STAND_IN_LOG"
run_make "$D" autonomous >/dev/null 2>&1 && pass || fail "autonomous after touching the mesh"
grep -q '^plan-sweep' "$STAND_IN_LOG" && pass || fail "touching the mesh did not re-plan"
grep -q '^probe-ribs' "$STAND_IN_LOG" && pass || fail "touching the mesh did not re-touch the ribs"
! grep -q '^cloud2mesh\|^phantom-sim cloud\|^stereo-\|^hand-eye\|^register-camera' "$STAND_IN_LOG" && pass \
  || fail "touching the mesh re-made the cloud or mesh: $(tr '\n' ' ' <"$STAND_IN_LOG")"
! grep -q '^trim-scan\|^pod-extract' "$STAND_IN_LOG" && pass || fail "touching the mesh re-ran the replay session"

# 4. Two seeds side by side (-j2) equal the same seeds one at a time; a second make does nothing.
: >"$STAND_IN_LOG"
run_make "$WORK/side" -j2 seeds SEEDS="1 2" >"$WORK/side.out" 2>&1 && pass || fail "seeds -j2: $(cat "$WORK/side.out")"
run_make "$WORK/one" seeds SEEDS=1 >/dev/null 2>&1 && run_make "$WORK/one" seeds SEEDS=2 >/dev/null 2>&1 && pass \
  || fail "seeds one at a time"
diff -r "$WORK/side" "$WORK/one" >"$WORK/diff" && pass || fail "side-by-side seeds differ: $(head -5 "$WORK/diff")"
grep -q "seed=2" "$WORK/side/seed-2/replay/freehand.h5" && grep -q "seed=1" "$WORK/side/seed-1/replay/freehand.h5" && pass \
  || fail "the seed sessions do not carry their seeds"
[ ! -e "$WORK/side/seed-1/extras" ] && pass || fail "seeds made the extras"
: >"$STAND_IN_LOG"
run_make "$WORK/side" -j2 seeds SEEDS="1 2" >/dev/null 2>&1
[ ! -s "$STAND_IN_LOG" ] && pass || fail "a second seeds run re-ran: $(tr '\n' ' ' <"$STAND_IN_LOG")"

# 5. A stage that fails leaves no output behind, and make stops with an error.
FAIL_TOOL=trim-scan run_make "$WORK/fail" replay >/dev/null 2>&1 && fail "a failing trim-scan passed" || pass
[ ! -e "$WORK/fail/replay/trimmed.h5" ] && [ ! -e "$WORK/fail/replay/replay.h5" ] && pass || fail "a failed stage left output"

# 5b. VISION=depth: the depth camera's cloud, no stereo front end in the session; a VISION of
# neither is refused. (stereo, the default, is the demo above.)
: >"$STAND_IN_LOG"
run_make "$WORK/depth" autonomous VISION=depth >"$WORK/depth.out" 2>&1 && pass || fail "VISION=depth: $(cat "$WORK/depth.out")"
grep -q "phantom-sim seed=1 cloud -o ROOT/autonomous/cloud.pcd" "$WORK/depth/autonomous/cloud.pcd" && pass \
  || fail "VISION=depth: the cloud is not phantom-sim cloud: $(cat "$WORK/depth/autonomous/cloud.pcd")"
! grep -q '^stereo-\|^hand-eye\|^register-camera' "$STAND_IN_LOG" && [ ! -e "$WORK/depth/autonomous/stereo" ] && pass \
  || fail "VISION=depth ran the stereo front end: $(tr '\n' ' ' <"$STAND_IN_LOG")"
run_make "$WORK/bad" autonomous VISION=lidar >"$WORK/bad.out" 2>&1 && fail "VISION=lidar passed" || pass
grep -q "VISION is stereo or depth" "$WORK/bad.out" && [ ! -e "$WORK/bad" ] && pass || fail "VISION=lidar: $(cat "$WORK/bad.out")"
# A scan configuration places the phantom for the eye-to-hand views and the registration as for the scans.
: >"$STAND_IN_LOG"
run_make "$WORK/conf" autonomous VISION=stereo CONFIG=examples/scan-config.json >/dev/null 2>&1
grep -q -- "--config examples/scan-config.json" "$WORK/conf/autonomous/stereo/hand-eye-views.json" \
  && grep -q -- "--config examples/scan-config.json" "$WORK/conf/autonomous/stereo/registration.json" && pass \
  || fail "CONFIG does not reach the eye-to-hand views and the registration"

# 6. A lab's inputs: FREEHAND and CLOUD are linked in, the phantom's truth stages are left out.
cp "$D/replay/freehand.h5" "$WORK/exam.h5"; cp "$D/autonomous/cloud.pcd" "$WORK/cloud.pcd"
: >"$STAND_IN_LOG"
run_make "$WORK/lab" replay autonomous FREEHAND="$WORK/exam.h5" CLOUD="$WORK/cloud.pcd" >"$WORK/lab.out" 2>&1 && pass \
  || fail "a session from given inputs: $(cat "$WORK/lab.out")"
[ -L "$WORK/lab/replay/freehand.h5" ] && [ -L "$WORK/lab/autonomous/cloud.pcd" ] && pass || fail "the given inputs are not linked"
! grep -q '^phantom-sim\|^stereo-\|^hand-eye\|^register-camera' "$STAND_IN_LOG" && pass \
  || fail "the phantom or its stereo front end ran for a lab session: $(tr '\n' ' ' <"$STAND_IN_LOG")"
! grep -q -- "--truth" "$WORK/lab/autonomous/shadow-under-rib.json" && pass || fail "shadow-fraction compared with a truth that is not there"
finish
