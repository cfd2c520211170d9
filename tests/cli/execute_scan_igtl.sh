# execute-scan --serve-igtl: a planned stretch served live over OpenIGTLink to a client built on
# libopenigtlink alone (igtl-test-client): every TRANSFORM and IMAGE passes its CRC and carries
# its name, the client got exactly what the server says it sent, the images are the session's
# frames; and the server's refusals (bad port, an address it cannot listen on) before the arm moves.
source "$(dirname "$0")/lib.sh"
E="$BIN/execute-scan"
PATH_JSON="$SRC/examples/paths/transverse-excerpt.json"

# Port 0: the server takes a free loopback port and logs it; the client connects as soon as it
# is known and reads until the server hangs up at the end of the scan.
"$E" "$PATH_JSON" -o "$WORK/live.h5" --summary "$WORK/live.json" --record-rate 100 --serve-igtl 0 2>"$WORK/err" &
pid=$!
port=""
for _ in $(seq 1 1500); do
  port=$(sed -n 's/.*serving the scan over OpenIGTLink on 127\.0\.0\.1:\([0-9][0-9]*\).*/\1/p' "$WORK/err")
  [ -n "$port" ] && break
  kill -0 "$pid" 2>/dev/null || break
  sleep 0.02
done
if [ -n "$port" ]; then
  "$BIN/../test-bin/igtl-test-client" 127.0.0.1 "$port" 30 60 >"$WORK/client.json" && pass || fail "client did not connect"
else
  fail "no port announced: $(cat "$WORK/err")"
fi
wait "$pid"
rc=$?
[ "$rc" = 0 ] && pass || fail "served run exit $rc: $(cat "$WORK/err")"
/usr/bin/python3 - "$WORK/client.json" "$WORK/live.json" "$WORK/live.h5" <<'PY' && pass || fail "what the client received"
import json, sys, h5py
c = json.load(open(sys.argv[1])); s = json.load(open(sys.argv[2])); live = s["igtl_live"]
f = h5py.File(sys.argv[3], "r"); us = f["streams/ultrasound"]
assert s["completed"], s
assert c["connected"] and c["bad_crc"] == 0 and not c["other"], c
assert c["transform_names"] == ["ProbeToReference"] and c["image_names"] == ["Image_Reference"], c
# Exactly what the server wrote, to its one client, nothing dropped at the queues.
assert c["transforms"] == live["transforms_sent"] and c["images"] == live["images_sent"], (c, live)
assert live["clients_accepted"] == 1 and live["clients_dropped"] == 0, live
assert live["transforms_dropped"] == 0 and live["images_dropped"] == 0, live
# Every recorded frame handed over; poses at 50 Hz of arm time over the recorded duration.
assert live["images_queued"] == s["images"] == us["frames"].shape[0], (live, s["images"])
assert abs(live["transforms_queued"] - 50.0 * s["duration_s"]) <= 2, (live, s["duration_s"])
# The client connected while the scan ran: most of it arrived.
assert c["transforms"] >= 0.5 * live["transforms_queued"] and c["images"] >= 0.5 * live["images_queued"], (c, live)
n, h, w = us["frames"].shape
assert c["image_sizes"] == ["%dx%dx1" % (w, h)], c
sx, sy = us.attrs["pixel_spacing_m"]
# (The IMAGE carries spacing x direction as one float matrix: what comes back is within float rounding.)
for isx, isy, isz in c["image_spacings_mm"]:
    assert abs(isx - 1e3 * sx) < 1e-4 and abs(isy - 1e3 * sy) < 1e-4 and abs(isz - 1.0) < 1e-6, c
assert c["images_grey_8bit"] and c["worst_rotation_orthonormality"] < 1e-5 and c["transform_timestamps_monotonic"], c
# Reference = the robot base: the probe is tens of centimetres from it (mm, not m).
r = sum(x * x for x in c["first_translation_mm"]) ** 0.5
assert 200.0 < r < 1200.0, c
PY
# Refusals before the arm moves: exit 2, no output.
O="$WORK/never.h5"
expect_exit 2 "$O" "--serve-igtl" -- "$E" "$PATH_JSON" -o "$O" --serve-igtl 70000
# An address of no interface here (TEST-NET-1, numeric: no name lookup).
expect_exit 2 "$O" "cannot listen on 192.0.2.1:0" -- "$E" "$PATH_JSON" -o "$O" --serve-igtl 0 --serve-igtl-host 192.0.2.1
# A port already taken (a listener on a free loopback port held by this test).
/usr/bin/python3 -c "
import socket, sys, time
s = socket.socket(); s.bind(('127.0.0.1', 0)); s.listen(1)
print(s.getsockname()[1], flush=True); time.sleep(60)" >"$WORK/taken" &
holder=$!
for _ in $(seq 1 500); do [ -s "$WORK/taken" ] && break; sleep 0.01; done
taken=$(cat "$WORK/taken")
expect_exit 2 "$O" "cannot listen on 127.0.0.1:$taken" -- "$E" "$PATH_JSON" -o "$O" --serve-igtl "$taken"
kill "$holder" 2>/dev/null
wait "$holder" 2>/dev/null
finish
