#!/usr/bin/env bash
# Screenshots of every section of a scan-report page, one PNG per section (report.html?only=ID
# shows that section alone), 1280x900 in headless Chromium, reduced to a 256-colour palette when
# larger than 300 KB.
#   scripts/report-screenshots.sh REPORT.html OUT_DIR [PREFIX] [SECTION...]
# e.g. scripts/report-screenshots.sh out/demo/autonomous/report.html docs report-autonomous
set -euo pipefail
page=$(realpath "$1")
out=$2
prefix=${3:-report}
shift $(($# < 3 ? $# : 3))
sections=("$@")
[ ${#sections[@]} -gt 0 ] || sections=(figures pod tracking forces ribs mesh3d volumes dhash provenance missing)
CHROMIUM=${CHROMIUM:-/usr/bin/chromium}
mkdir -p "$out"
for id in "${sections[@]}"; do
  png="$out/$prefix-$id.png"
  timeout 120 "$CHROMIUM" --headless --no-sandbox --disable-gpu --hide-scrollbars --virtual-time-budget=10000 \
    --window-size=1280,900 --screenshot="$png" "file://$page?only=$id" >/dev/null 2>&1
  /usr/bin/python3 - "$png" <<'PY'
import os, sys
from PIL import Image
p = sys.argv[1]
if os.path.getsize(p) > 300_000:
    Image.open(p).convert("RGB").quantize(256, method=Image.Quantize.MEDIANCUT).save(p, optimize=True)
print(p, os.path.getsize(p) // 1024, "KiB")
PY
done
