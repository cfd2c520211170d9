# The paper's volumetric chain on the digital phantom: a freehand exam (time-scale 0.2) ->
# sync-frames -> compound -> segment-lesion of the 20 mm echogenic hepatic lesion, against the
# phantom's truth (4.19 cm^3).
source "$(dirname "$0")/lib.sh"
"$BIN/phantom-sim" freehand -o "$WORK/f.h5" --time-scale 0.2 -q && pass || fail "freehand"
"$BIN/phantom-sim" truth -o "$WORK/truth.json" -q && pass || fail "truth"
"$BIN/sync-frames" "$WORK/f.h5" -o "$WORK/t.h5" -q && pass || fail "sync-frames"
# The liver around the lesion at 0.5 mm; MAX compounding keeps the lesion where some sweeps
# cross it under a shadow.
"$BIN/compound" "$WORK/t.h5" -o "$WORK/v.mha" --mask auto --extent 30,50,-10,110,130,70 --spacing 0.5 \
  --interpolation linear --compounding max --fill-holes --report "$WORK/c.json" -q && pass || fail "compound"
SEED=$(/usr/bin/python3 -c "
import json; l=[x for x in json.load(open('$WORK/truth.json'))['lesions'] if x['name']=='hepatic_metastasis'][0]
print(','.join(str(round(v*1000, 3)) for v in l['center_m']))")
"$BIN/segment-lesion" "$WORK/v.mha" --seed "$SEED" -o "$WORK/m.mha" --report "$WORK/r.json" --mpr "$WORK/mpr.png" -q && pass || fail "segment-lesion"
/usr/bin/python3 - "$WORK/r.json" "$WORK/truth.json" "$WORK/c.json" <<'PY' && pass || fail "lesion figures"
import json, sys
r, t, c = (json.load(open(p)) for p in sys.argv[1:])
l = [x for x in t["lesions"] if x["name"] == "hepatic_metastasis"][0]
true_cm3, centre = l["volume_cm3"], [v * 1000 for v in l["center_m"]]
err = (r["mask_volume_cm3"] - true_cm3) / true_cm3
off = sum((a - b) ** 2 for a, b in zip(r["centroid_mm"], centre)) ** 0.5
print(f"phantom lesion: mask {r['mask_volume_cm3']:.2f} cm3 (truth {true_cm3:.2f}, {100 * err:+.1f} %), bbox {r['bbox_volume_cm3']:.2f} cm3, "
      f"d_eq {r['equivalent_diameter_mm']:.1f} mm, centroid {off:.1f} mm from the truth; {c['frames_inserted']} frames")
assert abs(err) <= 0.15 and off <= 3.0, r
PY
finish
