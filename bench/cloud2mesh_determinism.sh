#!/usr/bin/env bash
# cloud2mesh five times on the phantom's cloud in each of four settings -- OMP_NUM_THREADS=1,
# OMP_NUM_THREADS=2, one core (taskset -c 0), and one core kept busy (yes > /dev/null) -- with the
# wall time and a hash of each mesh without its comment lines (provenance): every hash must agree.
# Usage: bench/cloud2mesh_determinism.sh BIN_DIR OUT_DIR
set -euo pipefail
BIN=$1; OUT=$2
mkdir -p "$OUT"
"$BIN/phantom-sim" cloud -o "$OUT/cloud.pcd" --force -q
for mode in omp1 omp2 onecore busy; do
  for i in 1 2 3 4 5; do
    busy=
    case $mode in
      omp1) pre=(env OMP_NUM_THREADS=1) ;;
      omp2) pre=(env OMP_NUM_THREADS=2) ;;
      onecore) pre=(taskset -c 0) ;;
      busy) pre=(env); yes > /dev/null & busy=$! ;;
    esac
    t0=$(date +%s%N)
    "${pre[@]}" "$BIN/cloud2mesh" "$OUT/cloud.pcd" -o "$OUT/mesh-$mode-$i.ply" --force -q
    t1=$(date +%s%N)
    [ -n "$busy" ] && kill "$busy" && wait "$busy" 2>/dev/null || true
    hash=$(grep -av '^comment' "$OUT/mesh-$mode-$i.ply" | sha256sum | cut -c1-16)
    printf '%s %d %d.%03d s %s\n' "$mode" "$i" $(((t1 - t0) / 1000000000)) $((((t1 - t0) / 1000000) % 1000)) "$hash"
  done
done | tee "$OUT/runs.txt"
[ "$(cut -d' ' -f5 "$OUT/runs.txt" | sort -u | wc -l)" = 1 ] && echo "all meshes identical" || { echo "meshes differ"; exit 1; }
