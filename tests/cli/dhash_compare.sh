# dhash-compare end to end: hashes equal to the Pillow reference, matrix, normalisation,
# session frames, nearest neighbour, heatmap; refusals of bad input.
source "$(dirname "$0")/lib.sh"
D="$BIN/dhash-compare"
EX="$SRC/examples"
IM=("$EX"/images/frame0.png "$EX"/images/frame1.png "$EX"/images/frame2.png "$EX"/images/frame3.png)

"$D" "${IM[@]}" --normalize-by 0 1 --heatmap "$WORK/h.png" -o "$WORK/r.json" -q && pass || fail "run"
/usr/bin/python3 "$SRC/scripts/dhash_reference.py" "${IM[@]}" > "$WORK/ref.txt" && pass || fail "reference"
/usr/bin/python3 - "$WORK/r.json" "$WORK/ref.txt" <<'PY' && pass || fail "figures"
import json, sys
r = json.load(open(sys.argv[1]))
ref = [l.split()[0] for l in open(sys.argv[2]) if l.strip()]
got = [e["dhash"] for e in r["images"]]
assert got == ref, (got, ref)
h = r["hamming"]
for i in range(4):
    assert h[i][i] == 0
    for j in range(4):
        assert h[i][j] == bin(int(got[i], 16) ^ int(got[j], 16)).count("1")
d = r["normalization"]["distance"]
assert d == h[0][1] and abs(r["normalized"][0][1] - 1.0) < 1e-12
assert all(abs(r["normalized"][i][j] - h[i][j] / d) < 1e-12 for i in range(4) for j in range(4))
assert r["provenance"]["tool"] == "dhash-compare"
PY
file "$WORK/h.png" | grep -q "PNG image" && pass || fail "heatmap is a PNG"

# Session frames 0,3 and the nearest among the images: a frame copied into examples/images
# must be found at distance 0.
"$D" --session "$EX/session_small.h5" --frames 0,3 --nearest-in "${IM[@]}" "$EX/session_small.h5" -o - -q > "$WORK/n.json" && pass || fail "nearest run"
/usr/bin/python3 - "$WORK/n.json" <<'PY' && pass || fail "nearest figures"
import json, sys
r = json.load(open(sys.argv[1]))
assert [e["source"].split("#")[1] for e in r["images"]] == ["0", "3"]
assert r["database_size"] == 12
for q in r["nearest"]:
    assert q["match"]["distance"] == 0, q   # the session itself is in the database
PY

# Bad input: exit 2, message names the file, no output.
echo "just text" > "$WORK/text.png"
head -c 3000 "${IM[1]}" > "$WORK/trunc.png"
expect_exit 2 "$WORK/o1.json" "text.png" -- "$D" "${IM[0]}" "$WORK/text.png" -o "$WORK/o1.json"
expect_exit 2 "$WORK/o2.json" "trunc.png" -- "$D" "${IM[0]}" "$WORK/trunc.png" -o "$WORK/o2.json"
expect_exit 2 "$WORK/o3.json" "absent.png" -- "$D" "$WORK/absent.png" -o "$WORK/o3.json"
expect_exit 2 "$WORK/o4.json" "frame 99 requested" -- "$D" --session "$EX/session_small.h5" --frames 99 -o "$WORK/o4.json"
expect_exit 2 "$WORK/o5.json" "out of range" -- "$D" "${IM[@]}" --normalize-by 0 7 -o "$WORK/o5.json"
expect_exit 2 "$WORK/o6.json" "cannot normalise by a zero distance" -- "$D" "${IM[0]}" "${IM[0]}" --normalize-by 0 1 -o "$WORK/o6.json"
echo "garbage" > "$WORK/s.h5"
expect_exit 2 "$WORK/o7.json" "s.h5: not an HDF5 file" -- "$D" --session "$WORK/s.h5" -o "$WORK/o7.json"
expect_exit 2 "$WORK/o8.png" "no images given" -- "$D" --heatmap "$WORK/o8.png"
finish
