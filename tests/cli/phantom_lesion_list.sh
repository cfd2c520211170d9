# phantom-sim --lesions: a lesion list replaces the default five lesions in the truth and in the
# images; bad lists are refused naming the file and the lesion (exit 2, no output).
source "$(dirname "$0")/lib.sh"
cat > "$WORK/list.json" <<'J'
{"lesions": [{"name": "cyst_a", "kind": "cyst", "diameter_m": 0.014, "center_m": [0.068, 0.088, 0.026], "organ": "liver"},
             {"kind": "cyst", "diameter_m": 0.012, "center_m": [0.030, 0.110, -0.050]}]}
J
"$BIN/phantom-sim" --lesions "$WORK/list.json" truth -o "$WORK/truth.json" -q && pass || fail "truth with a lesion list"
/usr/bin/python3 - "$WORK/truth.json" <<'PY' && pass || fail "the truth holds the list's lesions"
import json, sys
l = json.load(open(sys.argv[1]))["lesions"]
assert [x["name"] for x in l] == ["cyst_a", "cyst_2"], l
assert l[0]["kind"] == "cyst" and abs(l[0]["diameter_m"] - 0.014) < 1e-12
assert l[1]["organ"], l[1]  # the organ its centre lies in
PY
# The probe pointing straight down onto the list's second cyst, the image plane transverse
# through it (the default phantom has no lesion there).
POSE=0.030,0.160,-0.050,0.70710678,-0.70710678,0,0
"$BIN/phantom-sim" --lesions "$WORK/list.json" image --pose $POSE -o "$WORK/with.png" -q && pass || fail "image"
"$BIN/phantom-sim" image --pose $POSE -o "$WORK/without.png" -q && pass || fail "image, default lesions"
cmp -s "$WORK/with.png" "$WORK/without.png" && fail "the lesion list changes the image" || pass
bad() {  # bad NAME JSON EXPECTED-TEXT
  printf '%s' "$2" > "$WORK/$1.json"
  "$BIN/phantom-sim" --lesions "$WORK/$1.json" truth -o "$WORK/$1-truth.json" -q 2> "$WORK/$1.err"
  [ $? -eq 2 ] && grep -q "$1.json" "$WORK/$1.err" && grep -q "$3" "$WORK/$1.err" && [ ! -e "$WORK/$1-truth.json" ] \
    && pass || fail "$1: $(cat "$WORK/$1.err")"
}
bad kind '{"lesions": [{"kind": "solid", "diameter_m": 0.01, "center_m": [0.068, 0.088, 0.026]}]}' "schema"
bad organ '{"lesions": [{"kind": "cyst", "diameter_m": 0.01, "center_m": [0.068, 0.088, 0.026], "organ": "pancreas"}]}' "not inside the organ"
bad outside '{"lesions": [{"kind": "cyst", "diameter_m": 0.01, "center_m": [0.068, 0.5, 0.026]}]}' "not inside the phantom"
bad twice '{"lesions": [{"name": "a", "kind": "cyst", "diameter_m": 0.01, "center_m": [0.068, 0.088, 0.026]}, {"name": "a", "kind": "cyst", "diameter_m": 0.01, "center_m": [0.068, 0.088, 0.05]}]}' "used twice"
bad syntax '{"lesions": [' "json"
finish
