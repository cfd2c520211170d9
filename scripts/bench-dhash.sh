#!/usr/bin/env bash
# Benchmarks robus' dHash against the Pillow reference on the same fixture files
# (tests/data/dhash/NwirePhantomFreehand_*.png, 40 frames of 820 x 616) and prints the
# ratios. Usage: scripts/bench-dhash.sh [path/to/bench_dhash]   (default build/bench/bench_dhash)
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bench="${1:-$here/build/bench/bench_dhash}"
python=/usr/bin/python3   # Debian's python3-pil (Pillow 9.4)
[[ -x "$bench" ]] || { echo "bench-dhash: $bench not found (build target bench_dhash)" >&2; exit 2; }
shopt -s nullglob
files=("$here"/tests/data/dhash/NwirePhantomFreehand_*.png)
(( ${#files[@]} > 0 )) || { echo "bench-dhash: no fixture frames" >&2; exit 2; }

tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
echo "== robus bench_dhash" >&2
"$bench" --benchmark_format=json --benchmark_out="$tmp/robus.json" \
  --benchmark_out_format=json --benchmark_min_time=1 > /dev/null
echo "== Pillow reference ($($python -c 'import PIL; print(PIL.__version__)'))" >&2
$python "$here/scripts/dhash_reference.py" --bench --seconds 3 "${files[@]}" > "$tmp/pillow.json"

$python - "$tmp/robus.json" "$tmp/pillow.json" <<'PY'
import json, sys
robus = {b["name"]: b for b in json.load(open(sys.argv[1]))["benchmarks"]}
pil = json.load(open(sys.argv[2]))
def ips(name):
    b = robus.get(name)
    return b.get("items_per_second", float("nan")) if b and not b.get("error_occurred") else float("nan")
best = ips("BM_DhashInMemory/best")
label = robus["BM_DhashInMemory/best"].get("label", "")
decode = ips("BM_PngDecodeOnly")
e2e1 = ips("BM_EndToEndOneThread")
files1 = ips("BM_HashFiles/1/real_time")
filesN = ips("BM_HashFiles/0/real_time")
rows = [
    ("robus in-memory hash, 1 thread (%s)" % label, best, "hashes/s"),
    ("  avx512 kernel", ips("BM_DhashInMemory/avx512"), "hashes/s"),
    ("  avx2 kernel", ips("BM_DhashInMemory/avx2"), "hashes/s"),
    ("  sse2 kernel", ips("BM_DhashInMemory/sse2"), "hashes/s"),
    ("Pillow in-memory (convert+resize+compare)", pil["in_memory_hashes_per_s"], "hashes/s"),
    ("OpenCV PNG decode only (imread), 1 thread", decode, "frames/s"),
    ("robus end to end, 1 thread", e2e1, "frames/s"),
    ("robus end to end, hash_files 1 thread", files1, "frames/s"),
    ("robus end to end, hash_files all threads", filesN, "frames/s"),
    ("Pillow end to end (open+decode+hash)", pil["end_to_end_frames_per_s"], "frames/s"),
    ("Pillow decode only", pil["decode_only_frames_per_s"], "frames/s"),
    ("HammingIndex 1e5x1e5 random queries, 1 thread", ips("BM_HammingIndex/0/1/iterations:2/real_time"), "queries/s"),
    ("HammingIndex 1e5x1e5 random queries, all threads", ips("BM_HammingIndex/0/0/iterations:2/real_time"), "queries/s"),
    ("HammingIndex 1e5x1e5 near-duplicate queries, 1 thread", ips("BM_HammingIndex/1/1/iterations:2/real_time"), "queries/s"),
    ("linear scan (brute force) 1e5 db, 1 thread", ips("BM_HammingBruteForce/iterations:2"), "queries/s"),
]
for name, v, unit in rows:
    print("%-58s %12.1f %s" % (name, v, unit))
print()
print("ratio robus / Pillow in-memory hashing:          %6.1fx" % (best / pil["in_memory_hashes_per_s"]))
print("robus end-to-end cost vs decode only (1 thread):  %+6.1f %%" % ((decode / e2e1 - 1) * 100))
print("ratio robus end-to-end (1 thread) / Pillow:      %6.1fx" % (e2e1 / pil["end_to_end_frames_per_s"]))
print("ratio robus end-to-end all threads / 1 thread:   %6.2fx" % (filesN / files1))
print("HammingIndex 1e5 x 1e5 random, 1 thread:         %6.2f s total" % (1e5 / ips("BM_HammingIndex/0/1/iterations:2/real_time")))
PY
