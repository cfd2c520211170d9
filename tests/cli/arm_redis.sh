# execute-scan and probe-ribs over the SAI Redis keys against arm-sim, in lock step (the same
# run every time, faster than real time; real-time figures are a benchmark:
# scripts/bench-redis.sh). A private redis-server on a free loopback port, stopped at the end.
source "$(dirname "$0")/lib.sh"
E="$BIN/execute-scan"
EX="$SRC/examples"
PATH_JSON="$EX/paths/transverse-excerpt.json"
PY=/usr/bin/python3
start_redis

# The same path in process and over Redis: the tracking figures agree (issue 15: within 1.5x).
"$E" "$PATH_JSON" --no-images --record-rate 100 -o "$WORK/in.h5" --summary "$WORK/in.json" -q \
  && pass || fail "in-process run"
start_arm_sim lockstep --lockstep --no-images --summary "$WORK/sim.json" && pass || fail "arm-sim starts"
"$E" "$PATH_JSON" --arm "$REDIS_URL" --lockstep --no-images --record-rate 100 -o "$WORK/redis.h5" \
  --summary "$WORK/redis.json" -q && pass || fail "run over Redis"
sleep 0.3
stop_arm_sim
$PY - "$WORK/in.json" "$WORK/redis.json" "$WORK/sim.json" <<'PY' && pass || fail "Redis figures against in-process"
import json, sys
a, b, sim = (json.load(open(p)) for p in sys.argv[1:4])
assert b["completed"] and not b["safety_stop"], b["stop_reason"]
for k in ("position_error_mean_m", "force_error_mean_N", "orientation_error_mean_deg"):
    for x, y in zip(a[k], b[k]):
        assert y <= 1.5 * x + 1e-5, (k, a[k], b[k])
assert b["peak_force_N"] < b["force_cap_N"], b["peak_force_N"]
link = b["arm"]["link"]
assert b["arm"]["driver"].startswith("robus arm-sim") and link["driver_counters"] and link["lockstep"], b["arm"]
assert link["commands"] == b["cycles"] + 1 or abs(link["commands"] - b["cycles"]) < 500, (link["commands"], b["cycles"])
assert sim["controller_sessions"] == 1 and sim["watchdog_trips"] == 0 and sim["final_status"] == "waiting", sim
assert sim["peak_force_N"] < 20.0 and sim["cycles"] >= b["cycles"], sim
# The run over Redis says it cannot be re-run to the same bytes; the in-process one says nothing.
assert b["provenance"]["reproducible"] is False \
    and b["provenance"]["not_reproducible_because"].startswith("the arm is another process"), b["provenance"]
assert "reproducible" not in a["provenance"], a["provenance"]
assert "reproducible" not in sim["provenance"], sim["provenance"]  # lock step
print("in process", a["position_error_mean_m"], "over Redis", b["position_error_mean_m"])
PY
h5dump -a /metadata/arm "$WORK/redis.h5" >/dev/null 2>&1 || h5ls -r "$WORK/redis.h5" | grep -q metadata/arm \
  && pass || fail "the session names its arm"

# A replay over Redis: the in-process scan's own session as the reference.
start_arm_sim replay --lockstep --no-images && pass || fail "arm-sim for the replay"
"$E" --replay "$WORK/in.h5" --arm "$REDIS_URL" --lockstep --no-images --record-rate 100 -o "$WORK/replay.h5" \
  --summary "$WORK/replay.json" -q && pass || fail "replay over Redis"
stop_arm_sim
$PY -c "
import json; s = json.load(open('$WORK/replay.json'))
assert s['source'] == 'replay' and s['completed'] and s['force_samples'] > 3000 and s['peak_force_N'] < 20, s" \
  && pass || fail "replay over Redis figures"

# Frames over OpenIGTLink from arm-sim's probe; their loss stops the scan (image_loss).
start_arm_sim images --lockstep --igtl-port 0 --summary "$WORK/sim-images.json" && pass || fail "arm-sim with images"
IGTL_PORT=$($PY -c "import json; print(json.load(open('$WORK/images.ready'))['igtl_port'])")
# A scanner's image calibration comes from the scan configuration (here one that is not the
# simulated probe's, so that the session shows it is the one used).
$PY - "$WORK/calib.json" <<'PY'
import json, sys
json.dump({"image_to_probe": {"rotation_wxyz": [0.7071067811865476, 0.7071067811865476, 0.0, 0.0],
                              "translation_m": [-0.0689, 0.0, 0.0068]}}, open(sys.argv[1], "w"))
PY
"$E" "$PATH_JSON" --arm "$REDIS_URL" --lockstep --images "igtl://127.0.0.1:$IGTL_PORT" --record-rate 100 \
  --config "$WORK/calib.json" -o "$WORK/images.h5" --summary "$WORK/images.json" -q \
  && pass || fail "run with frames over OpenIGTLink"
stop_arm_sim
$PY - "$WORK/images.json" "$WORK/images.h5" <<'PY' && pass || fail "frames over OpenIGTLink"
import json, sys, h5py
s = json.load(open(sys.argv[1]))
# Lock step: arm-sim renders at the arm's own times, 7 Hz of arm time as in process.
assert s["completed"] and abs(s["images"] - 7.0 * s["duration_s"]) <= 3, (s["images"], s["duration_s"], s["stop_reason"])
link = s["arm"]["link"]["images"]
assert link["frames"] >= s["images"] and link["garbage"] == 0 and link["skipped"] == 0, link
f = h5py.File(sys.argv[2], "r")
assert f["streams/ultrasound/frames"].shape[0] == s["images"]
assert f["streams/ultrasound/frames"].shape[1:] == (256, 256), f["streams/ultrasound/frames"].shape
m = f["streams/ultrasound"].attrs["image_to_probe"].reshape(4, 4)
assert abs(m[0, 3] + 0.0689) < 1e-9 and abs(m[2, 3] - 0.0068) < 1e-9 and abs(m[2, 1] - 1.0) < 1e-9, m
PY
start_arm_sim image-loss --lockstep --igtl-port 0 --inject image-loss@6 --summary "$WORK/sim-image-loss.json"
IGTL_PORT=$($PY -c "import json; print(json.load(open('$WORK/image-loss.ready'))['igtl_port'])")
"$E" "$PATH_JSON" --arm "$REDIS_URL" --lockstep --images "igtl://127.0.0.1:$IGTL_PORT" --record-rate 100 \
  -o "$WORK/image-loss.h5" --summary "$WORK/image-loss.json" -q 2>"$WORK/image-loss.err"
rc=$?
stop_arm_sim
[ "$rc" = 3 ] && pass || fail "image-loss: exit $rc, expected 3: $(cat "$WORK/image-loss.err")"
$PY -c "
import json; s = json.load(open('$WORK/image-loss.json')); sim = json.load(open('$WORK/sim-image-loss.json'))
stop = [e for e in s['safety_events'] if e['stop']][-1]
assert stop['kind'] == 'image_loss' and 6.0 < stop['t_s'] < 8.5, stop
assert sim['faults'][0]['injected'] and sim['peak_force_N'] < 20, sim" && pass || fail "image-loss figures"
h5dump -H "$WORK/image-loss.h5" >/dev/null && pass || fail "image-loss: the session does not read back"

# Another vendor's arm over Redis too: the KUKA iiwa 14 (docs/robots.md), a configuration change only.
IIWA="$EX/robots/iiwa14.urdf"
IIWA_CONFIG="$EX/scan-config-iiwa14.json"
start_arm_sim iiwa --lockstep --no-images --robot "$IIWA" --config "$IIWA_CONFIG" --summary "$WORK/sim-iiwa.json" \
  && pass || fail "arm-sim with the iiwa"
"$E" "$PATH_JSON" --arm "$REDIS_URL" --lockstep --no-images --robot "$IIWA" --config "$IIWA_CONFIG" \
  --record-rate 100 -o "$WORK/iiwa.h5" --summary "$WORK/iiwa.json" -q && pass || fail "iiwa over Redis"
stop_arm_sim
$PY -c "
import json; s = json.load(open('$WORK/iiwa.json')); sim = json.load(open('$WORK/sim-iiwa.json'))
assert s['completed'] and s['arm']['robot'] == sim['robot'] != 'panda', (s['arm'], sim['robot'])
assert max(s['position_error_mean_m']) < 3e-3 and s['peak_force_N'] < 17, s" && pass || fail "iiwa over Redis figures"

# probe-ribs over Redis: a few touches of the bisecting search on the true skin; --tip is the
# simulated bench's and is refused for a Redis arm.
"$BIN/phantom-sim" truth -o "$WORK/truth.json" --mesh "$WORK/skin.ply" --quiet && pass || fail "truth"
"$BIN/plan-sweep" serpentine "$WORK/skin.ply" --axis sagittal --width 0.035 --region=-0.3,0,-0.15,0.3,0.5,0.15 \
  --u-lat 1,0,0 -o "$WORK/sagittal.json" --quiet && pass || fail "sagittal plan"
expect_exit 2 "$WORK/r.json" "--tip shapes the simulated arm's touch probe" -- \
  "$BIN/probe-ribs" "$WORK/skin.ply" "$WORK/sagittal.json" --arm "$REDIS_URL" --lockstep --tip 0.01 -o "$WORK/r.json"
start_arm_sim ribs --lockstep --tip 0.01 --summary "$WORK/sim-ribs.json" && pass || fail "arm-sim with the touch tip"
"$BIN/probe-ribs" "$WORK/skin.ply" "$WORK/sagittal.json" --arm "$REDIS_URL" --lockstep --strategy bisect \
  --max-probes 6 -o "$WORK/ribs.json" -q 2>"$WORK/ribs.err"
rc=$?
stop_arm_sim
$PY -c "
import json; r = json.load(open('$WORK/ribs.json')); sim = json.load(open('$WORK/sim-ribs.json'))
assert r['probe_count'] == 6 and r['inputs']['arm'].startswith('redis://'), r['probe_count']
ok = [m for m in r['measurements'] if m['status'] == 'ok']
assert len(ok) >= 4, r['measurements']
assert sim['controller_sessions'] >= 6 and sim['watchdog_trips'] == 0 and sim['peak_force_N'] < 20, sim
print('probe-ribs over Redis:', [(m['class'], round(m['stiffness_N_per_m'])) for m in r['measurements']])" \
  && pass || fail "probe-ribs over Redis (exit $rc): $(tail -2 "$WORK/ribs.err")"

# Every injected fault ends in a safety stop (exit 3) at a force below the cap, with the session
# written up to the stop; arm-sim sees the arm released.
for fault in ft-dropout ft-nan ft-freeze state-nan latency:40 drop-commands disconnect; do
  name=${fault%%:*}
  start_arm_sim "$name" --lockstep --no-images --inject "$fault@9.8" --summary "$WORK/sim-$name.json" \
    || { fail "arm-sim for $fault"; continue; }
  "$E" "$PATH_JSON" --arm "$REDIS_URL" --lockstep --no-images --record-rate 100 -o "$WORK/f-$name.h5" \
    --summary "$WORK/f-$name.json" -q 2>"$WORK/f-$name.err"
  rc=$?
  # Cut off, the controller cannot release the arm: arm-sim's lock-step watchdog (2 s) holds it.
  [ "$name" = disconnect ] && sleep 2.5
  stop_arm_sim
  [ "$rc" = 3 ] && pass || fail "$fault: exit $rc, expected 3: $(cat "$WORK/f-$name.err")"
  h5dump -H "$WORK/f-$name.h5" >/dev/null && pass || fail "$fault: the session does not read back"
  $PY - "$WORK/f-$name.json" "$WORK/sim-$name.json" "$fault" <<'PY' && pass || fail "$fault: stop figures"
import json, sys
s, sim, fault = json.load(open(sys.argv[1])), json.load(open(sys.argv[2])), sys.argv[3]
assert s["safety_stop"] and not s["completed"], s["stop_reason"]
f = sim["faults"][0]
assert f["injected"] and f["peak_force_after_fault_N"] < 20.0 and sim["peak_force_N"] < 20.0, sim
assert f["fault_to_release_ms"] is not None and f["fault_to_release_ms"] < 3000, f
stop = [e for e in s["safety_events"] if e["stop"]][-1]
expect = {"ft-dropout": "stale_sensor", "ft-freeze": "stale_sensor", "ft-nan": "non_finite_sensor",
          "state-nan": "non_finite_sensor", "latency": "arm_stop", "drop-commands": "arm_stop",
          "disconnect": "arm_failure"}[fault.split(":")[0]]
assert stop["kind"] == expect, (fault, stop, s["stop_reason"])
# Detected within a few cycles of the fault (the first command came at the controller's t = 0).
# (F/T and joint state: the transport's 20 ms tolerance, then the runner's 5 ms)
assert 9.8 <= stop["t_s"] <= 9.8 + {"latency": 0.05, "ft-dropout": 0.03, "ft-freeze": 0.03}.get(fault.split(":")[0], 0.02), (fault, stop)
# Where the arm still takes commands and its joint state holds, the probe is lifted off the skin.
if fault.split(":")[0] in ("ft-dropout", "ft-nan", "ft-freeze"):
    assert s["retracted_after_stop_m"] > 0.04 and sim["final_contact_force_N"] == 0.0, (s["retracted_after_stop_m"], sim)
if fault == "disconnect":
    assert sim["watchdog_trips"] == 1 and sim["final_status"].startswith("hold:"), sim
if fault == "drop-commands":
    assert sim["watchdog_trips"] == 1 and 10.0 <= sim["hold_latency_ms"] <= 12.0, sim
print(fault, "stop", stop["kind"], "at", stop["t_s"], "release after", f["fault_to_release_ms"], "ms")
PY
done

# The controller killed mid-scan: the driver's watchdog holds the arm, which comes to rest.
start_arm_sim kill --lockstep --no-images --summary "$WORK/sim-kill.json" && pass || fail "arm-sim for SIGKILL"
# (the 84 s sagittal excerpt: still scanning when the kill comes, whatever the machine's speed)
"$E" "$EX/paths/sagittal-lesion-excerpt.json" --arm "$REDIS_URL" --lockstep --no-images --record-rate 100 \
  -o "$WORK/kill.h5" -q &
CPID=$!
sleep 6
kill -KILL $CPID
wait $CPID 2>/dev/null
sleep 3.5  # arm-sim's lock-step watchdog: 2 s without a step request
stop_arm_sim
$PY -c "
import json; s = json.load(open('$WORK/sim-kill.json'))
assert s['watchdog_trips'] == 1 and s['final_status'].startswith('hold:'), s
h = s['holds'][0]
assert 'watchdog' in h['reason'] and h['to_rest_ms'] is not None and h['to_rest_ms'] < 1000, h
assert s['peak_force_N'] < 20.0, s" && pass || fail "SIGKILL: the arm is held: $(cat "$WORK/sim-kill.json")"

# A driver that does not compensate gravity: the controller adds g(q) (--no-driver-gravity), and
# a controller that would not is refused before anything moves (arm-sim's identity says so).
start_arm_sim nograv --lockstep --no-images --no-gravity-compensation && pass || fail "arm-sim without gravity"
"$E" "$PATH_JSON" --arm "$REDIS_URL" --lockstep --no-driver-gravity --no-images --record-rate 100 \
  -o "$WORK/nograv.h5" --summary "$WORK/nograv.json" -q && pass || fail "scan adding gravity"
expect_exit 2 "$WORK/never2.h5" "does not compensate gravity: give --no-driver-gravity" -- \
  "$E" "$PATH_JSON" --arm "$REDIS_URL" --lockstep --no-images -o "$WORK/never2.h5"
stop_arm_sim
$PY - "$WORK/in.json" "$WORK/nograv.json" <<'PY' && pass || fail "gravity added by the controller: figures"
import json, sys
a, b = json.load(open(sys.argv[1])), json.load(open(sys.argv[2]))
assert b["completed"], b["stop_reason"]
for x, y in zip(a["position_error_mean_m"], b["position_error_mean_m"]):
    assert y <= 1.5 * x + 1e-5, (a["position_error_mean_m"], b["position_error_mean_m"])
assert b["peak_force_N"] < 20, b["peak_force_N"]
PY

# Refusals: exit 2 before anything moves.
O="$WORK/never.h5"
expect_exit 2 "$O" "a password on the command line" -- "$E" "$PATH_JSON" --arm "redis://:secret@127.0.0.1:$REDIS_PORT" -o "$O"
expect_exit 2 "$O" "expected sim or redis://" -- "$E" "$PATH_JSON" --arm "tcp://127.0.0.1" -o "$O"
expect_exit 2 "$O" "--lockstep is for a Redis arm" -- "$E" "$PATH_JSON" --lockstep -o "$O"
expect_exit 2 "$O" "unknown fault" -- "$BIN/arm-sim" --redis "$REDIS_URL" --inject "meteor@3"
expect_exit 2 "$O" "latency:MS@T" -- "$BIN/arm-sim" --redis "$REDIS_URL" --inject "latency@3"
# No driver on the keys: a runtime failure naming the key, nothing written.
expect_exit 1 "$O" "::sensors::NoSuchRobot::joint_positions" -- \
  "$E" "$PATH_JSON" --arm "$REDIS_URL" --robot-name NoSuchRobot -o "$O"
# A driver that drives another robot than the controller's model.
sed 's/<robot name="[^"]*"/<robot name="other_arm"/' "$EX/robots/panda_arm.urdf" > "$WORK/other.urdf"
start_arm_sim other --lockstep --no-images --robot "$WORK/other.urdf"
expect_exit 2 "$O" "drives robot 'other_arm', but the controller's model is" -- \
  "$E" "$PATH_JSON" --arm "$REDIS_URL" --lockstep -o "$O"
stop_arm_sim

finish
