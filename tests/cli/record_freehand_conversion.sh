# record-freehand's streaming conversion of the journal into the session: SIGKILL during the
# conversion leaves the journal, which recovers to the same session as an uninterrupted
# conversion (every dataset equal) holding every sample the sources counted; SIGINT during the
# conversion (--recover's) stops it with exit 1, no session, no temporary file and the journal
# unchanged; a second signal to the recorder (the first ends the recording) stops its own
# conversion the same way, and the journal it leaves recovers every sample. That one is lock-step:
# the recorder is stopped (SIGSTOP) while both signals are sent, so they are pending before it can
# begin converting, and the second one counts wherever it lands (core/stop_signals.h counts them).
source "$(dirname "$0")/lib.sh"
R="$BIN/record-freehand"
PEER="$BIN/record-peer"
PY=/usr/bin/python3

# wait_line FILE TEXT: until TEXT appears in FILE (the tool's stderr), 20 s at most.
wait_line() { for i in $(seq 2000); do grep -qF -- "$2" "$1" 2>/dev/null && return 0; sleep 0.01; done; return 1; }

# same_datasets A B: the two sessions hold the same datasets, equal value for value, with the same attributes.
same_datasets() {
  $PY - "$1" "$2" <<'PY'
import h5py, sys, numpy as np
a, b = h5py.File(sys.argv[1]), h5py.File(sys.argv[2])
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
PY
}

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
record kill 12
wait_line "$WORK/kill.err" "converting the journal" || fail "the conversion never began: $(cat "$WORK/kill.err")"
kill -KILL $REC_PID
wait $REC_PID 2>/dev/null
kill $PEER_PID 2>/dev/null; wait $PEER_PID 2>/dev/null
J="$WORK/kill.h5.journal"
[ -e "$J" ] && [ ! -e "$WORK/kill.h5" ] && pass || fail "SIGKILL during the conversion: journal kept, no session"
SUM=$(md5sum < "$J")

# 2. The journal converted in full: nothing lost.
"$R" --recover "$J" -o "$WORK/full.h5" --report "$WORK/full.json" 2> "$WORK/full.err" && pass || fail "recover: $(cat "$WORK/full.err")"
[ "$(md5sum < "$J")" = "$SUM" ] && pass || fail "the conversion changed the journal"
# A journal long enough that a signal sent when its conversion begins always lands in it: the
# recording's records again and again after its header (the repeats go back in time, so the
# conversion reads and drops them; nothing but the reading time changes).
BIG="$WORK/big.journal"
$PY - "$J" "$BIG" <<'PY'
import struct, sys
data = open(sys.argv[1], "rb").read()
header_end = 8 + 12 + struct.unpack("<I", data[12:16])[0]
with open(sys.argv[2], "wb") as f:
    f.write(data)
    for _ in range(25):
        f.write(data[header_end:])
PY
BIGSUM=$(md5sum < "$BIG")
"$R" --recover "$BIG" -o "$WORK/big-full.h5" -q && pass || fail "recover the long journal"
# The same journal again after a conversion killed half way: the same session.
"$R" --recover "$BIG" -o "$WORK/again.h5" 2> "$WORK/again.err" &
PID=$!
wait_line "$WORK/again.err" "converting the journal"
kill -KILL $PID
wait $PID 2>/dev/null
[ ! -e "$WORK/again.h5" ] && [ "$(md5sum < "$BIG")" = "$BIGSUM" ] && pass || fail "a killed --recover leaves no session and the journal as it was"
"$R" --recover "$BIG" -o "$WORK/again.h5" --force -q && pass || fail "recover after a killed recover"
same_datasets "$WORK/big-full.h5" "$WORK/again.h5" && pass || fail "the recovered sessions are the same"
$PY - "$WORK/full.h5" "$WORK/full.json" "$WORK/big-full.h5" <<'PY' && pass || fail "nothing lost; the repeats dropped"
import h5py, json, sys, numpy as np
a, rep, big = h5py.File(sys.argv[1]), json.load(open(sys.argv[2])), h5py.File(sys.argv[3])
# The repeats go back in time and are dropped, but for their last sample, stamped as the last
# one kept (non-decreasing stamps are kept): the recording's samples, then at most one per repeat.
for k in ("wrench", "probe_pose", "ultrasound"):
    t, tb = a["streams/%s/t" % k][:], big["streams/%s/t" % k][:]
    assert np.array_equal(t, tb[:len(t)]) and len(tb) - len(t) <= 25 and np.all(tb[len(t):] == t[-1]), k
assert np.array_equal(a["streams/wrench/force"][()], big["streams/wrench/force"][:len(a["streams/wrench/t"])])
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
"$R" --recover "$BIG" -o "$WORK/int.h5" 2> "$WORK/int.err" &
PID=$!
wait_line "$WORK/int.err" "converting the journal"
kill -INT $PID
wait $PID
RC=$?
[ "$RC" = 1 ] && [ ! -e "$WORK/int.h5" ] && ! ls -a "$WORK" | grep -q '^\.int\.tmp' && [ "$(md5sum < "$BIG")" = "$BIGSUM" ] \
  && grep -qF "journal is intact" "$WORK/int.err" && pass || fail "SIGINT during --recover (exit $RC): $(cat "$WORK/int.err")"

# 4. Ctrl-C, then SIGTERM, to the recorder: the first ends the recording, the second stops the
# conversion: exit 1, no session, no temporary file, the journal left; --recover converts it to a
# session holding every sample the sources counted, the same twice over.
start_peer second
record second 30
for i in $(seq 2000); do [ "$(stat -c %s "$WORK/second.h5.journal" 2>/dev/null || echo 0)" -gt 2000000 ] && break; sleep 0.01; done
kill -STOP $REC_PID
for i in $(seq 2000); do [ "$(cut -d' ' -f3 /proc/$REC_PID/stat 2>/dev/null)" = T ] && break; sleep 0.01; done
kill -INT $REC_PID
kill -TERM $REC_PID
kill -CONT $REC_PID
wait $REC_PID
RC=$?
kill $PEER_PID 2>/dev/null; wait $PEER_PID 2>/dev/null
J2="$WORK/second.h5.journal"
[ "$RC" = 1 ] && [ ! -e "$WORK/second.h5" ] && [ -s "$J2" ] && ! ls -a "$WORK" | grep -q '^\.second\.tmp' \
  && grep -qF "journal is intact" "$WORK/second.err" && pass || fail "a second signal during the recorder's conversion (exit $RC): $(cat "$WORK/second.err")"
cp "$J2" "$WORK/second-copy.journal"
"$R" --recover "$J2" -o "$WORK/second-a.h5" -q && "$R" --recover "$WORK/second-copy.journal" -o "$WORK/second-b.h5" -q \
  && pass || fail "recover the journal a second signal left"
same_datasets "$WORK/second-a.h5" "$WORK/second-b.h5" && pass || fail "the two recoveries of the journal a second signal left differ"
$PY - "$WORK/second-a.h5" <<'PY' && pass || fail "the journal a second signal left recovers every sample"
import h5py, json, sys, numpy as np
a = h5py.File(sys.argv[1])
rec = json.loads(a["metadata/recording"][()])
stats = rec["stats"]
assert stats["stopped_by_signal"] is True, stats
c = stats["counters"]
status = a["streams/probe_pose/status"][:]
assert a["streams/wrench/t"].shape[0] == c["ft"]["samples"] > 500, c
assert a["streams/ultrasound/frames"].shape[0] == c["images"]["samples"] > 10, c
assert int(np.sum(status == 1)) == c["pose"]["samples"] > 50, (int(np.sum(status == 1)), c)
PY

finish
