#!/usr/bin/env bash
# Figure: record-freehand against loopback peers (record-peer, a separate process) at the rates of
# the paper's rig - F/T 1 kHz over RDT, tracking 120 Hz and 640x480 images at 30 Hz over one
# OpenIGTLink connection - for DURATION seconds: samples lost per stream, end-to-end latency
# (sender's wall clock at send -> recorder's host stamp at reception), the recorder's peak RSS
# and the time it takes to convert the journal into the session (wall clock and CPU).
#   bash scripts/bench-record.sh [BIN_DIR=build/bin] [DURATION=60] [WORK_DIR=mktemp] [FRAMES]
# FRAMES: a PLUS sequence whose frames the peer streams in a loop instead of its 640x480 pattern
# (e.g. /work/shared/data/plus/SpinePhantomFreehand.igs.mha: real 820x616 B-mode frames, which
# compress as a scanner's do; the pattern compresses far better).
set -euo pipefail
BIN=${1:-build/bin}
DUR=${2:-60}
WORK=${3:-$(mktemp -d)}
FRAMES=${4:-}
mkdir -p "$WORK"
rm -f "$WORK/peer.jsonl" "$WORK/rdt_send.csv" "$WORK/bench.h5" "$WORK/bench.json"
IMAGES=(--image-width 640 --image-height 480)
[ -n "$FRAMES" ] && IMAGES=(--frames-from "$FRAMES")
"$BIN/record-peer" --ft-rate 1000 --pose-rate 120 --image-rate 30 "${IMAGES[@]}" \
  --duration $((DUR + 5)) --send-log "$WORK/rdt_send.csv" -o "$WORK/peer.jsonl" &
PEER=$!
for i in $(seq 100); do [ -s "$WORK/peer.jsonl" ] && break; sleep 0.05; done
PORTS=$(head -1 "$WORK/peer.jsonl")
RP=$(/usr/bin/python3 -c "import json,sys; print(json.loads(sys.argv[1])['rdt_port'])" "$PORTS")
IP=$(/usr/bin/python3 -c "import json,sys; print(json.loads(sys.argv[1])['igtl_port'])" "$PORTS")
rm -f "$WORK/bench.h5"
/usr/bin/time -o "$WORK/time.txt" -f "record-freehand: %e s wall, %U s user, %S s sys, max RSS %M kB" \
  "$BIN/record-freehand" --ft "netft://127.0.0.1:$RP" --tracker "igtl://127.0.0.1:$IP" --images igtl --no-bias \
  --duration "$DUR" --no-narration -o "$WORK/bench.h5" --report "$WORK/bench.json" -q --force < /dev/null
wait $PEER
cat "$WORK/time.txt"
/usr/bin/python3 - "$WORK" <<'PY'
import csv, json, sys, h5py, numpy as np
w = sys.argv[1]
s = h5py.File(w + "/bench.h5")
rep = json.load(open(w + "/bench.json"))
# The conversion's wall clock and CPU time come from the recorder's report, the peak RSS of the
# whole run (recording and conversion) from /usr/bin/time.
tm = open(w + "/time.txt").read().split()
rss_mb = int(tm[tm.index("RSS") + 1]) / 1000.0
if "conversion_s" in rep:
    print("conversion: %.2f s wall (%.1fx faster than the %.1f s recorded), %.2f s CPU (%.1fx); peak RSS %.0f MB; session %.0f MB"
          % (rep["conversion_s"], rep["duration_s"] / max(rep["conversion_s"], 1e-9), rep["duration_s"],
             rep["conversion_cpu_s"], rep["duration_s"] / max(rep["conversion_cpu_s"], 1e-9), rss_mb,
             __import__("os").path.getsize(w + "/bench.h5") / 1e6))
else:
    print("peak RSS %.0f MB (this record-freehand reports no conversion time)" % rss_mb)
zero = json.loads(s["metadata/clock"][()])["realtime_at_zero_s"]
def stats(lat):
    lat = np.asarray(lat) * 1000
    return "median %.3f ms, p99 %.3f ms, max %.2f ms" % (np.median(lat), np.percentile(lat, 99), lat.max())
# F/T: RDT sequence gaps; latency against the peer's send log.
seq = s["streams/wrench/sequence"][:].astype(np.int64)
t = s["streams/wrench/t"][:]
lost = int(np.sum(np.diff(seq) - 1))
send = {}
with open(w + "/rdt_send.csv") as f:
    for row in csv.DictReader(f):
        send[int(row["rdt_sequence"])] = float(row["t_send_unix_s"])
lat = [t[i] + zero - send[q] for i, q in enumerate(seq) if q in send]
dur = t[-1] - t[0]
print("F/T   : %d samples in %.1f s (%.1f Hz), lost %d (sequence gaps), recorder counted dropped %d garbage %d; latency %s"
      % (len(seq), dur, (len(seq) - 1) / dur, lost, rep["counters"]["ft"]["dropped"], rep["counters"]["ft"]["garbage"], stats(lat)))
# Poses: the sender stamps each at sending, 120 per second; a pose behind an image leaves late,
# so count by span: (span x 120 + 1) expected.
# INVALID status entries (dropouts) are not poses the peer sent: count the OK ones.
ok = s["streams/probe_pose/status"][:] == 1
td = s["streams/probe_pose/t_device"][:][ok]
tp = s["streams/probe_pose/t"][:][ok]
lost = max(0, int(round((td[-1] - td[0]) * 120.0)) + 1 - len(td))  # +-1 from send jitter
print("pose  : %d samples in %.1f s (%.1f Hz), lost %d, %d INVALID entries; latency %s"
      % (len(td), tp[-1] - tp[0], (len(td) - 1) / (tp[-1] - tp[0]), lost, int(np.sum(~ok)), stats(tp + zero - td)))
# Images: the peer writes the frame index into the first 8 bytes.
fr = s["streams/ultrasound/frames"]
idx = np.array([np.frombuffer(fr[i, 0, :8].tobytes(), dtype="<u8")[0] for i in range(fr.shape[0])])
ti = s["streams/ultrasound/t"][:]
tdi = s["streams/ultrasound/t_device"][:]
lost = int(np.sum(np.diff(idx) - 1))
print("images: %d frames %dx%d in %.1f s (%.2f Hz), lost %d (index gaps); latency %s"
      % (len(idx), fr.shape[2], fr.shape[1], ti[-1] - ti[0], (len(idx) - 1) / (ti[-1] - ti[0]), lost, stats(ti + zero - tdi)))
print("peer sent:", open(w + "/peer.jsonl").read().splitlines()[-1])
PY
