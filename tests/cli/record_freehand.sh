# record-freehand end to end: the simulated expert through loopback RDT/OpenIGTLink peers (the
# recording path, calibration, narration), and its refusals of bad usage.
source "$(dirname "$0")/lib.sh"
R="$BIN/record-freehand"
PEER="$BIN/record-peer"
PY=/usr/bin/python3

# 1. --simulate: the expert's exam (time-scale 0.02: about 7 s) through the whole recording path.
"$R" --simulate --time-scale 0.02 -o "$WORK/sim.h5" --report "$WORK/sim.json" -q && pass || fail "simulate run"
[ ! -e "$WORK/sim.h5.journal" ] && pass || fail "journal left behind after a clean stop"
"$BIN/phantom-sim" freehand --time-scale 0.02 --no-images -o "$WORK/exam.h5" -q && pass || fail "reference exam"
$PY - "$WORK/sim.h5" "$WORK/exam.h5" "$WORK/sim.json" <<'PY' && pass || fail "simulated recording figures"
import h5py, json, sys, numpy as np
s, e, rep = h5py.File(sys.argv[1]), h5py.File(sys.argv[2]), json.load(open(sys.argv[3]))
assert rep["clean_stop"] and rep["counters"]["ft"]["dropped"] == 0 and rep["counters"]["ft"]["garbage"] == 0, rep
assert rep["provenance"]["reproducible"] is False and "live recording" in rep["provenance"]["not_reproducible_because"]
prov = s.attrs["provenance"]
assert '"reproducible":false' in (prov.decode() if isinstance(prov, bytes) else prov), prov  # the session says so too
assert s.attrs["format"] == b"robus-session" or s.attrs["format"] == "robus-session"
assert s["streams/wrench"].attrs["frame"] in (b"phantom", "phantom")
dur = e["streams/wrench/t"][-1]
n = len(s["streams/wrench/t"])
assert n >= 0.97 * 1000 * dur, (n, dur)                      # 1 kHz, nothing lost
assert len(s["streams/ultrasound/t"]) >= 6 * dur, len(s["streams/ultrasound/t"])
for k in ("probe_pose", "wrench", "ultrasound"):
    t = s["streams/%s/t" % k][:]
    assert np.all(np.diff(t) >= 0), k
    assert len(s["streams/%s/t_device" % k]) == len(t), k
# The calibration (not the identity) recovers the expert's probe pose: every recorded position is
# one of the exam's (float32 mm on the wire: ~0.01 um). Matched by position, not by a clock
# offset: on a loaded machine (the sanitized suite at -j2) the peer falls behind real time and
# the lag between its stream and the exam's clock drifts through the recording.
sp, ep = s["streams/probe_pose/position"][:], e["streams/probe_pose/position"][:]
near = np.array([np.min(np.linalg.norm(ep - p, axis=1)) for p in sp])
assert np.median(near) < 1e-5 and np.percentile(near, 90) < 1e-4, (np.median(near), np.percentile(near, 90))
# Forces: the peer sends exam sample (sequence - 1 + K) as RDT record `sequence`, for one integer
# K; align on it (host stamps bunch on a busy machine, sequences do not). The magnitude survives
# exactly (1 uN counts).
sf, seq = s["streams/wrench/force"][:], s["streams/wrench/sequence"][:].astype(int)
ef = e["streams/wrench/force"][:]
def pair(K):
    i = seq - 1 + K
    m = (i >= 1) & (i < len(ef))
    return sf[m], ef[i[m]]
def magnitude_error(K):
    a, b = pair(K)
    return np.abs(np.linalg.norm(a, axis=1) - np.linalg.norm(b, axis=1))
K = min(range(-800, 1), key=lambda k: np.median(magnitude_error(k)))
assert magnitude_error(K).max() < 1e-5, (K, magnitude_error(K).max())
# The direction: the recorder turns each reading with the tracked rotation at its host stamp,
# interpolated between the recorded poses around it (journal_to_session.cpp). The expected force
# is rebuilt from the data, not from a clock: the exam's force turned back into the probe frame
# with the exam's tracked rotation at that sample, then with the recorded rotation at the
# reading's host stamp. However late the peers ran (the sanitized suite at load 4-5), the two
# turn alike; a wrong calibration or frame does not. The residual is the exam's own: its force
# uses the true rotation, the poses are 120 Hz samples of an exam run 50x fast.
def rotation(q):  # unit quaternions (w, x, y, z) -> rotation matrices
    w, x, y, z = q.T
    return np.stack([np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
                     np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
                     np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1)], -2)
def rotation_at(stream, at):  # between the valid samples around each time (nlerp; ~slerp at these steps)
    ok = stream["status"][:] == 1
    t, q = stream["t"][:][ok], stream["orientation"][:][ok]
    j = np.clip(np.searchsorted(t, at, side="right"), 1, len(t) - 1)
    a = np.clip((at - t[j - 1]) / np.maximum(t[j] - t[j - 1], 1e-12), 0, 1)[:, None]
    q1 = q[j] * np.where(np.sum(q[j - 1] * q[j], 1) < 0, -1.0, 1.0)[:, None]
    r = (1 - a) * q[j - 1] + a * q1
    return rotation(r / np.linalg.norm(r, axis=1)[:, None])
i = seq - 1 + K
m = (i >= 1) & (i < len(ef))
R_rec = rotation_at(s["streams/probe_pose"], s["streams/wrench/t"][:][m])
R_exam = rotation_at(e["streams/probe_pose"], e["streams/wrench/t"][:][i[m]])
expect = np.einsum("nij,nj->ni", R_rec, np.einsum("nkj,nk->nj", R_exam, ef[i[m]]))
a, b = sf[m], ef[i[m]]
big = np.linalg.norm(b, axis=1) > 2.0
cos = np.sum(a[big] * expect[big], 1) / np.linalg.norm(a[big], axis=1) / np.linalg.norm(expect[big], axis=1)
ang = np.degrees(np.arccos(np.clip(cos, -1, 1)))
assert np.median(ang) < 0.5 and np.percentile(ang, 95) < 5.0, (np.median(ang), np.percentile(ang, 95))
# Narration became the expert's labelled ranges.
organs = [o.decode() if isinstance(o, bytes) else o for o in s["annotations/organ"][:]]
assert organs[:3] == ["liver", "gallbladder", "pancreas"], organs
PY

# 5. Bad usage and bad input: exit 2, a clear message, no output.
expect_exit 2 "$WORK/x1.h5" "no input" -- "$R" -o "$WORK/x1.h5"
expect_exit 2 "$WORK/x2.h5" "expected netft://HOST[:PORT] or redis://" -- "$R" --ft "udp://1.2.3.4" -o "$WORK/x2.h5"
expect_exit 2 "$WORK/x3.h5" "expected igtl://HOST[:PORT]" -- "$R" --tracker "http://x" -o "$WORK/x3.h5"
expect_exit 2 "$WORK/x4.h5" "--images igtl takes the images" -- "$R" --images igtl -o "$WORK/x4.h5"
expect_exit 2 "$WORK/x5.h5" "absent.avi: no such capture device" -- "$R" --images "opencv:$WORK/absent.avi" -o "$WORK/x5.h5"
expect_exit 2 "" "output exists" -- "$R" --simulate -o "$WORK/sim.h5"
printf 'not json' > "$WORK/cal.json"
expect_exit 2 "$WORK/x6.h5" "cal.json" -- "$R" --ft netft://127.0.0.1 --calibration "$WORK/cal.json" -o "$WORK/x6.h5"
printf '{"marker_to_probe": [2,0,0,0, 0,1,0,0, 0,0,1,0, 0,0,0,1]}' > "$WORK/cal2.json"
expect_exit 2 "$WORK/x7.h5" "marker_to_probe: the rotation part is not a rotation" -- "$R" --ft netft://127.0.0.1 --calibration "$WORK/cal2.json" -o "$WORK/x7.h5"
printf 'garbage' > "$WORK/bad.journal"
expect_exit 2 "$WORK/x8.h5" "bad.journal: not a robus recording journal" -- "$R" --recover "$WORK/bad.journal" -o "$WORK/x8.h5"
: > "$WORK/x9.h5.journal"
expect_exit 2 "$WORK/x9.h5" "a journal exists" -- "$R" --ft netft://127.0.0.1 -o "$WORK/x9.h5"
finish
