# record-freehand's streaming conversion of the journal into the session: SIGKILL during the
# conversion leaves the journal, which recovers to the same session as an uninterrupted
# conversion (every dataset equal) holding every sample the sources counted; SIGINT during the
# conversion (the recorder's, after the signal that ended the recording, and --recover's) stops
# it with exit 1, no session, no temporary file and the journal unchanged.
source "$(dirname "$0")/lib.sh"
R="$BIN/record-freehand"
PEER="$BIN/record-peer"
PY=/usr/bin/python3

# wait_line FILE TEXT: until TEXT appears in FILE (the tool's stderr), 20 s at most.
wait_line() { for i in $(seq 2000); do grep -qF -- "$2" "$1" 2>/dev/null && return 0; sleep 0.01; done; return 1; }

# A recording against loopback peers at the paper rig's rates, 640x480 images at 30 Hz.
start_peer() {
  "$PEER" --ft-rate 1000 --pose-rate 120 --image-rate 30 --image-width 640 --image-height 480 --duration 30 \
    -o "$WORK/$1.peer.jsonl" &
  PEER_PID=$!
  for i in $(seq 200); do [ -s "$WORK/$1.peer.jsonl" ] && break; sleep 0.05; done
  PORTS=$(head -1 "$WORK/$1.peer.jsonl")
  RP=$($PY -c "import json,sys; print(json.loads(sys.argv[1])['rdt_port'])" "$PORTS")
  IP=$($PY -c "import json,sys; print(json.loads(sys.argv[1])['igtl_port'])" "$PORTS")
}
record() {  # record NAME DURATION: the recorder in the background, stderr in $WORK/NAME.err
  "$R" --ft "netft://127.0.0.1:$RP" --tracker "igtl://127.0.0.1:$IP" --images igtl --no-bias --no-narration \
    --duration "$2" -o "$WORK/$1.h5" --force < /dev/null 2> "$WORK/$1.err" &
  REC_PID=$!
}

# 1. SIGKILL while the recorder converts: the journal stays, no session.
start_peer kill
record kill 8
wait_line "$WORK/kill.err" "converting the journal" || fail "the conversion never began: $(cat "$WORK/kill.err")"
kill -KILL $REC_PID
wait $REC_PID 2>/dev/null
kill $PEER_PID 2>/dev/null; wait $PEER_PID 2>/dev/null
J="$WORK/kill.h5.journal"
[ -e "$J" ] && [ ! -e "$WORK/kill.h5" ] && pass || fail "SIGKILL during the conversion: journal kept, no session"
SUM=$(md5sum < "$J")

# 2. The journal converted in full, and again after a conversion killed half way: the same session.
"$R" --recover "$J" -o "$WORK/full.h5" --report "$WORK/full.json" 2> "$WORK/full.err" && pass || fail "recover: $(cat "$WORK/full.err")"
"$R" --recover "$J" -o "$WORK/again.h5" 2> "$WORK/again.err" &
PID=$!
wait_line "$WORK/again.err" "converting the journal"
kill -KILL $PID
wait $PID 2>/dev/null
[ ! -e "$WORK/again.h5" ] && [ "$(md5sum < "$J")" = "$SUM" ] && pass || fail "a killed --recover leaves no session and the journal as it was"
"$R" --recover "$J" -o "$WORK/again.h5" --force -q && pass || fail "recover after a killed recover"
$PY - "$WORK/full.h5" "$WORK/again.h5" "$WORK/full.json" <<'PY' && pass || fail "the recovered sessions are the same, nothing lost"
import h5py, json, sys, numpy as np
a, b, rep = h5py.File(sys.argv[1]), h5py.File(sys.argv[2]), json.load(open(sys.argv[3]))
names = []
a.visititems(lambda n, o: names.append(n) if isinstance(o, h5py.Dataset) else None)
other = []
b.visititems(lambda n, o: other.append(n) if isinstance(o, h5py.Dataset) else None)
assert sorted(names) == sorted(other), (names, other)
for n in names:
    x, y = a[n][()], b[n][()]
    if isinstance(x, np.ndarray):
        assert x.shape == y.shape and np.array_equal(x, y, equal_nan=x.dtype.kind == "f"), n
    else:
        assert x == y, n
    for k in a[n].attrs:
        assert np.array_equal(a[n].attrs[k], b[n].attrs[k]), (n, k)
# Nothing lost: every sample the sources counted is in the session (the sources' counters are in
# the journal's stats record; a recording killed in its conversion had written them).
stats = json.loads(a["metadata/recording"][()])["stats"]["counters"]
status = a["streams/probe_pose/status"][:]
assert a["streams/wrench/t"].shape[0] == stats["ft"]["samples"] > 7000, stats
assert a["streams/ultrasound/frames"].shape[0] == stats["images"]["samples"] > 200, stats
assert int(np.sum(status == 1)) == stats["pose"]["samples"] > 900, (int(np.sum(status == 1)), stats)
assert a["streams/ultrasound/frames"].shape[1:] == (480, 640)
assert rep["images"] == stats["images"]["samples"] and rep["conversion_s"] > 0
idx = [int(np.frombuffer(a["streams/ultrasound/frames"][i, 0, :8].tobytes(), "<u8")[0]) for i in range(a["streams/ultrasound/frames"].shape[0])]
assert np.all(np.diff(idx) == 1), "frames lost or reordered"
PY

# 3. SIGINT during --recover: exit 1, no session, no temporary file, the journal unchanged.
"$R" --recover "$J" -o "$WORK/int.h5" 2> "$WORK/int.err" &
PID=$!
wait_line "$WORK/int.err" "converting the journal"
kill -INT $PID
wait $PID
RC=$?
[ "$RC" = 1 ] && [ ! -e "$WORK/int.h5" ] && ! ls -a "$WORK" | grep -q '^\.int\.tmp' && [ "$(md5sum < "$J")" = "$SUM" ] \
  && grep -qF "journal is intact" "$WORK/int.err" && pass || fail "SIGINT during --recover (exit $RC): $(cat "$WORK/int.err")"

# 4. The recorder stopped by SIGINT, then SIGINT again while it converts: the journal stays for --recover.
start_peer twice
record twice 30
sleep 5
kill -INT $REC_PID
wait_line "$WORK/twice.err" "converting the journal"
kill -INT $REC_PID
wait $REC_PID
RC=$?
kill $PEER_PID 2>/dev/null; wait $PEER_PID 2>/dev/null
[ "$RC" = 1 ] && [ -e "$WORK/twice.h5.journal" ] && [ ! -e "$WORK/twice.h5" ] && pass \
  || fail "a second SIGINT stops the conversion and keeps the journal (exit $RC): $(tail -3 "$WORK/twice.err")"
"$R" --recover "$WORK/twice.h5.journal" -o "$WORK/twice.h5" --report "$WORK/twice.json" -q && \
  $PY -c "import json; r=json.load(open('$WORK/twice.json')); assert r['clean_stop'] and r['images'] > 10 and r['wrench_samples'] > 500, r" \
  && pass || fail "the journal of the interrupted conversion recovers"

finish
