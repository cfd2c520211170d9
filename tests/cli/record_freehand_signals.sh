# record-freehand crash safety: SIGINT stops cleanly; after SIGKILL the journal holds all but the
# last second and --recover turns it into a session another tool reads.
source "$(dirname "$0")/lib.sh"
R="$BIN/record-freehand"
PEER="$BIN/record-peer"
PY=/usr/bin/python3

# SIGINT: a clean stop, the session written, the journal removed.
wait_journal() { for i in $(seq 400); do [ -e "$1" ] && return; sleep 0.05; done; }
"$R" --simulate --time-scale 0.05 -o "$WORK/int.h5" --report "$WORK/int.json" -q &
PID=$!
wait_journal "$WORK/int.h5.journal"
sleep 3
kill -INT $PID
wait $PID && pass || fail "SIGINT exit code"
[ -e "$WORK/int.h5" ] && [ ! -e "$WORK/int.h5.journal" ] && pass || fail "SIGINT: session written, journal removed"
$PY -c "import json; r=json.load(open('$WORK/int.json')); assert r['stopped_by_signal'] and r['clean_stop'] and r['wrench_samples'] > 2000, r" \
  && pass || fail "SIGINT report"

# SIGKILL: the journal holds everything older than a second; --recover turns it into a session.
"$R" --simulate --time-scale 0.05 -o "$WORK/kill.h5" -q &
PID=$!
wait_journal "$WORK/kill.h5.journal"
sleep 4
KILL_T=$($PY -c "import time; print(time.time())")
kill -KILL $PID
wait $PID 2>/dev/null
[ -e "$WORK/kill.h5.journal" ] && [ ! -e "$WORK/kill.h5" ] && pass || fail "SIGKILL leaves the journal"
"$R" --recover "$WORK/kill.h5.journal" -o "$WORK/kill.h5" --report "$WORK/kill.json" -q && pass || fail "recover"
$PY - "$WORK/kill.h5" "$WORK/kill.json" "$KILL_T" <<'PY' && pass || fail "recovered session holds all but the last second"
import h5py, json, sys, numpy as np
s, r, kill_t = h5py.File(sys.argv[1]), json.load(open(sys.argv[2])), float(sys.argv[3])
zero = json.loads(s["metadata/clock"][()])["realtime_at_zero_s"]
assert not r["clean_stop"]
for k in ("wrench", "probe_pose", "ultrasound"):
    t = s["streams/%s/t" % k][:]
    assert t[-1] + zero > kill_t - 1.0, (k, kill_t - (t[-1] + zero))
w = s["streams/wrench/t"][:]
seq = s["streams/wrench/sequence"][:]
# No holes: every RDT record up to the end (host stamps may bunch on a busy machine).
assert np.all(np.diff(seq) == 1) and np.max(np.diff(w)) < 0.1 and len(w) > 3000, (np.max(np.diff(w)), len(w))
PY
"$BIN/pod-extract" "$WORK/kill.h5" -o "$WORK/kill_pod.csv" -q && pass || fail "recovered session readable by another tool"

finish
