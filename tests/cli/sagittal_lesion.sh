# The lesion figure of the sagittal robot sweep (issue 7): the three lateral legs of a demo's
# sagittal serpentine that pass over the 20 mm hepatic lesion (examples/paths, fixed data)
# executed on the simulated arm -> sync-frames -> compound as the demo does -> segment-lesion,
# against the phantom's truth (4.19 cm^3). The legs cross the lesion under rib shadows: pasted
# into the volume, the shadows' penumbra made dark stripes through the lesion; and the grown
# region ends on the border echo's outer flank (+29 % here). compound leaves the shadows out
# (--shadows auto with --mask auto), segment-lesion puts the edge on the crest (--boundary radial).
source "$(dirname "$0")/lib.sh"
"$BIN/execute-scan" "$SRC/examples/paths/sagittal-lesion-excerpt.json" -o "$WORK/scan.h5" --summary "$WORK/s.json" \
  --record-rate 100 -q && pass || fail "execute-scan"
"$BIN/phantom-sim" truth -o "$WORK/truth.json" -q && pass || fail "truth"
"$BIN/sync-frames" "$WORK/scan.h5" -o "$WORK/t.h5" -q && pass || fail "sync-frames"
"$BIN/compound" "$WORK/t.h5" -o "$WORK/v.mha" --mask auto --extent 30,50,-10,110,130,70 --spacing 0.5 \
  --interpolation linear --compounding max --fill-holes --threads 2 --report "$WORK/c.json" -q && pass || fail "compound"
SEED=$(/usr/bin/python3 -c "
import json; l=[x for x in json.load(open('$WORK/truth.json'))['lesions'] if x['name']=='hepatic_metastasis'][0]
print(','.join(str(round(v*1000, 3)) for v in l['center_m']))")
"$BIN/segment-lesion" "$WORK/v.mha" --seed "$SEED" -o "$WORK/m.mha" --report "$WORK/r.json" -q && pass || fail "segment-lesion"
/usr/bin/python3 - "$WORK/r.json" "$WORK/truth.json" "$WORK/c.json" <<'PY' && pass || fail "sagittal lesion figures"
import json, sys
r, t, c = (json.load(open(p)) for p in sys.argv[1:])
l = [x for x in t["lesions"] if x["name"] == "hepatic_metastasis"][0]
true_cm3, centre = l["volume_cm3"], [v * 1000 for v in l["center_m"]]
err = (r["mask_volume_cm3"] - true_cm3) / true_cm3
off = sum((a - b) ** 2 for a, b in zip(r["centroid_mm"], centre)) ** 0.5
b = r["boundary"]
print(f"sagittal lesion: mask {r['mask_volume_cm3']:.2f} cm3 (truth {true_cm3:.2f}, {100 * err:+.1f} %), grown region "
      f"{r['grown_volume_cm3']:.2f} cm3, bbox {r['bbox_volume_cm3']:.2f} cm3, centroid {off:.1f} mm from the truth; "
      f"{c['frames_inserted']} frames, {100 * c['shadows']['share']:.0f} % of the footprint left out as shadow; "
      f"{b['rays_border_echo']} of {b['rays']} rays on a border echo")
assert c["shadows"]["excluded"] and c["shadows"]["share"] > 0.2, c["shadows"]
assert b["method"] == "radial" and b["refined"] and b["rays_border_echo"] > b["rays"] / 2, b
assert abs(err) <= 0.15 and off <= 2.0, r
assert 6.0 < r["bbox_volume_cm3"] < 11.0, r["bbox_volume_cm3"]
PY
finish
