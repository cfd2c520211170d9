#!/usr/bin/env bash
# Peak memory of the tools that read a session frame by frame (issue 20), on a synthetic synced
# session of MINUTES at 30 Hz, 640x480 (bench_make_long_session, written a frame at a time):
# compound (0.5 mm, linear, MAX), sync-frames and dhash-compare (every frame hashed, and its
# nearest frame found in the same session: 2 x the frames hashed, no matrix), each under
# /usr/bin/time -v.
# Usage: [TOOLS_BIN=DIR] scripts/bench-session-memory.sh [BUILD_DIR] [MINUTES] [TOOLS...]   (TOOLS: compound sync-frames dhash-compare)
# TOOLS_BIN: the build whose tools are measured (default BUILD_DIR/bin; e.g. another checkout's, for "before").
# SESSION: an existing session to measure on instead of generating one (e.g. one kept from an
#   earlier run: generating 10 minutes takes about 5 min and 4.4 GB).
#   e.g. scripts/bench-session-memory.sh build 10 compound
set -euo pipefail
BUILD=${1:-build}
MINUTES=${2:-10}
shift $(( $# > 2 ? 2 : $# ))
TOOLS=("$@")
BIN=${TOOLS_BIN:-$BUILD/bin}
[ ${#TOOLS[@]} -gt 0 ] || TOOLS=(compound sync-frames)
WORK=$(mktemp -d)
trap 'rm -rf "$WORK"' EXIT
if [ -n "${SESSION:-}" ]; then
  [ -f "$SESSION" ] || { echo "bench-session-memory: $SESSION: no such file" >&2; exit 2; }
  echo "session: $SESSION, $(du -m "$SESSION" | cut -f1) MB on disk"
else
  SESSION="$WORK/session-${MINUTES}min.h5"
  "$BUILD/bench/bench_make_long_session" "$SESSION" "$MINUTES" 30 640 480
  echo "session: $MINUTES min at 30 Hz, 640x480, $(du -m "$SESSION" | cut -f1) MB on disk"
fi
peak() { sed -n 's/.*Maximum resident set size (kbytes): \([0-9]*\)/\1/p' "$1" | awk '{printf "%.1f MB", $1 * 1024 / 1e6}'; }
wall() { sed -n 's/.*Elapsed (wall clock) time (h:mm:ss or m:ss): //p' "$1"; }
for tool in "${TOOLS[@]}"; do
  case "$tool" in
    compound) /usr/bin/time -v "$BIN/compound" "$SESSION" -o "$WORK/volume.mha" --spacing 0.5 --interpolation linear \
                --compounding max --threads 2 --force --quiet 2> "$WORK/time-$tool.txt" || { cat "$WORK/time-$tool.txt" >&2; exit 1; } ;;
    sync-frames) /usr/bin/time -v "$BIN/sync-frames" "$SESSION" -o "$WORK/tracked.h5" --force --quiet \
                   2> "$WORK/time-$tool.txt" || { cat "$WORK/time-$tool.txt" >&2; exit 1; } ;;
    dhash-compare) /usr/bin/time -v "$BIN/dhash-compare" "$SESSION" --nearest-in "$SESSION" --max-matrix 0 -o "$WORK/dhash.json" \
                     --force --quiet 2> "$WORK/time-$tool.txt" || { cat "$WORK/time-$tool.txt" >&2; exit 1; } ;;
    *) echo "bench-session-memory: unknown tool $tool" >&2; exit 2 ;;
  esac
  echo "$tool: peak RSS $(peak "$WORK/time-$tool.txt"), wall $(wall "$WORK/time-$tool.txt")"
done
