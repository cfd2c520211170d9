#!/usr/bin/env bash
# Run a command against arm-sim (the simulated bench as a SAI Redis driver process), with a
# private redis-server on a free loopback port; both are stopped afterwards, however the command
# ends, and the command's exit code is returned.
#
#   scripts/with-arm-sim.sh [--bin DIR] [ARM-SIM OPTIONS...] -- COMMAND [ARGS...]
#
# In COMMAND's arguments @ARM@ becomes the Redis URL (redis://127.0.0.1:PORT) and @IMAGES@ the
# OpenIGTLink URL of arm-sim's frames (give arm-sim --igtl-port 0 for them). Example:
#   scripts/with-arm-sim.sh --lockstep --igtl-port 0 -- \
#     build/bin/execute-scan examples/paths/transverse-excerpt.json --arm @ARM@ --lockstep --images @IMAGES@ -o scan.h5
set -euo pipefail
BIN=${BIN:-build/bin}
SIM_ARGS=()
while [ $# -gt 0 ] && [ "$1" != "--" ]; do
  if [ "$1" = "--bin" ]; then BIN=$2; shift 2; continue; fi
  SIM_ARGS+=("$1"); shift
done
[ $# -gt 1 ] || { echo "usage: $0 [--bin DIR] [arm-sim options] -- COMMAND [ARGS...]" >&2; exit 2; }
shift
WORK=$(mktemp -d)
PORT=$(/usr/bin/python3 -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')
redis-server --port "$PORT" --bind 127.0.0.1 --save '' --appendonly no --loglevel warning --dir "$WORK" \
  >"$WORK/redis.log" 2>&1 &
REDIS=$!
SIM=
cleanup() {
  [ -n "$SIM" ] && kill -TERM "$SIM" 2>/dev/null && wait "$SIM" 2>/dev/null
  kill "$REDIS" 2>/dev/null; wait "$REDIS" 2>/dev/null
  rm -rf "$WORK"
}
trap cleanup EXIT
for _ in $(seq 100); do redis-cli -p "$PORT" ping >/dev/null 2>&1 && break; sleep 0.05; done
"$BIN/arm-sim" --redis "redis://127.0.0.1:$PORT" -o "$WORK/ready" "${SIM_ARGS[@]}" &
SIM=$!
for _ in $(seq 200); do [ -s "$WORK/ready" ] && break; kill -0 "$SIM" 2>/dev/null || exit 1; sleep 0.05; done
IGTL=$(/usr/bin/python3 -c 'import json, sys; print(json.load(open(sys.argv[1]))["igtl_port"])' "$WORK/ready")
ARGS=()
for a in "$@"; do
  a=${a//@ARM@/redis://127.0.0.1:$PORT}
  a=${a//@IMAGES@/igtl://127.0.0.1:$IGTL}
  ARGS+=("$a")
done
set +e
"${ARGS[@]}"
rc=$?
sleep 0.7  # arm-sim (lock step) sees the controller's release at its next step-request timeout
exit $rc
