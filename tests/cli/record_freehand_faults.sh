# record-freehand against record-peer (a separate process) with faults: garbage RDT datagrams,
# lost records, STATUS messages, bad CRCs, a dropped OpenIGTLink connection; typed narration.
source "$(dirname "$0")/lib.sh"
R="$BIN/record-freehand"
PEER="$BIN/record-peer"
PY=/usr/bin/python3

# record-peer (separate process) -> record-freehand, with faults: garbage RDT datagrams, lost
#    records, STATUS messages, bad CRCs, an OpenIGTLink connection that drops; typed narration.
"$PEER" --duration 8 --garbage-every 100 --skip-every 250 --status-messages --igtl-bad-crc --igtl-drop-at 2.5 \
  --image-width 160 --image-height 120 > "$WORK/peer.out" &
PEER_PID=$!
for i in $(seq 50); do [ -s "$WORK/peer.out" ] && break; sleep 0.1; done
RP=$($PY -c "import json; print(json.loads(open('$WORK/peer.out').readline())['rdt_port'])")
IP=$($PY -c "import json; print(json.loads(open('$WORK/peer.out').readline())['igtl_port'])")
# Narration starts once the recorder is up (its journal exists): loading takes a while on a busy machine.
(for i in $(seq 200); do [ -e "$WORK/peer.h5.journal" ] && break; sleep 0.05; done
 sleep 1; echo "liver sagittal: right lobe"; sleep 1.5; echo "lesion seen"; sleep 1; echo "end") | \
  "$R" --ft "netft://127.0.0.1:$RP" --tracker "igtl://127.0.0.1:$IP" --images igtl --duration 5 \
  -o "$WORK/peer.h5" --report "$WORK/peer.json" -q && pass || fail "record from record-peer"
wait $PEER_PID
$PY - "$WORK/peer.h5" "$WORK/peer.json" <<'PY' && pass || fail "faults counted, file intact"
import h5py, json, sys, numpy as np
s, r = h5py.File(sys.argv[1]), json.load(open(sys.argv[2]))
c = r["counters"]
assert 30 <= c["ft"]["garbage"] <= 60, c["ft"]                    # one per 100 of ~4900 records
assert 12 <= c["ft"]["dropped"] <= 26, c["ft"]                     # one per 250
assert c["pose"]["unexpected"] > 0 and c["pose"]["garbage"] >= 1 and c["pose"]["reconnects"] >= 1, c["pose"]
assert len(s["streams/wrench/t"]) > 4500
assert len(s["streams/ultrasound/t"]) > 100
assert s["streams/ultrasound/frames"].shape[1:] == (120, 160)
org = [o.decode() if isinstance(o, bytes) else o for o in s["annotations/organ"][:]]
txt = [o.decode() if isinstance(o, bytes) else o for o in s["annotations/text"][:]]
assert org[0] == "liver" and txt[0] == "right lobe" and "lesion seen" in txt, (org, txt)
t0, t1 = s["annotations/t_start"][0], s["annotations/t_end"][0]
assert 0.5 < t0 < 1.5 and 2.8 < t1 < 4.2 and 1.8 < t1 - t0 < 2.9, (t0, t1)
ev = json.loads(s["metadata/recording"][()])["events"]
assert any(e["kind"] == "disconnected" for e in ev) and any(e["kind"] == "reconnected" for e in ev), ev
PY

finish
