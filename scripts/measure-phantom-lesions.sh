#!/usr/bin/env bash
# The phantom's lesions measured as a new user would (issue 19's table): each tracked session
# compounded around each lesion exactly as the demo compounds the liver (compound --mask auto
# --spacing 0.5 --interpolation linear --compounding max --fill-holes, the extent the truth
# centre +-25 mm, and its coverage mask), segment-lesion seeded at the true centre with that
# mask (a cyst's fluid at grey 0 is imaged); volume and equivalent diameter against the truth
# (phantom-sim truth).
# Usage: scripts/measure-phantom-lesions.sh OUTDIR TRACKED.h5 [TRACKED.h5 ...]   (BIN=build/bin)
set -euo pipefail
BIN=${BIN:-build/bin}
out=$1; shift
mkdir -p "$out"
"$BIN/phantom-sim" truth -o "$out/truth.json" --force -q
for tracked in "$@"; do
  name=$(basename "$tracked" .h5)
  /usr/bin/python3 - "$out/truth.json" <<'PY' > "$out/$name-lesions.txt"
import json, sys
for l in json.load(open(sys.argv[1]))["lesions"]:
    c = [1000 * v for v in l["center_m"]]
    print(l["name"], ",".join("%.1f" % v for v in c),
          ",".join("%.1f" % (v - 25) for v in c) + "," + ",".join("%.1f" % (v + 25) for v in c))
PY
  while read -r lesion seed extent; do
    vol="$out/$name-$lesion.mha"
    "$BIN/compound" "$tracked" -o "$vol" --mask auto --extent "$extent" --spacing 0.5 --interpolation linear \
      --compounding max --fill-holes --threads 2 --coverage "$out/$name-$lesion-coverage.mha" --force -q
    "$BIN/segment-lesion" "$vol" --seed "$seed" --coverage "$out/$name-$lesion-coverage.mha" --not-imaged-ok -o "$out/$name-$lesion-mask.mha" \
      --report "$out/$name-$lesion.json" --force -q || echo "$name $lesion: segment-lesion failed ($?)" >&2
  done < "$out/$name-lesions.txt"
done
/usr/bin/python3 - "$out" "$@" <<'PY'
import json, math, os, sys
out = sys.argv[1]
truth = json.load(open(os.path.join(out, "truth.json")))["lesions"]
errors = []
print("| lesion (truth) | " + " | ".join(os.path.basename(t)[:-3] for t in sys.argv[2:]) + " |")
for l in truth:
    d = 1000 * l["diameter_m"]
    v = math.pi / 6 * (d / 10) ** 3
    row = "| %s, %s, %.0f mm (%.2f cm3) |" % (l["name"], l["kind"], d, v)
    for t in sys.argv[2:]:
        p = os.path.join(out, os.path.basename(t)[:-3] + "-" + l["name"] + ".json")
        if not os.path.exists(p):
            row += " failed |"; continue
        r = json.load(open(p))
        if not r.get("imaged", True):
            row += " not imaged |"; continue
        e = 100 * (r["mask_volume_cm3"] / v - 1)
        errors.append(abs(e))
        row += " %.2f cm3 (%+.1f %%), %.1f mm |" % (r["mask_volume_cm3"], e, r["equivalent_diameter_mm"])
    print(row)
if errors:
    print("imaged: %d, mean |error| %.1f %%, worst %.1f %%" % (len(errors), sum(errors) / len(errors), max(errors)))
PY
