# Shared helpers for the CLI tests, sourced by each tests/cli/*.sh (ctest skips this file).
set -u
BIN=$1
SRC=$2
WORK=$(mktemp -d)
trap 'rm -rf "$WORK"' EXIT
FAILS=0
PASSES=0

pass() { PASSES=$((PASSES + 1)); }
fail() { echo "FAIL: $*"; FAILS=$((FAILS + 1)); }

# expect_exit CODE OUTPUT_THAT_MUST_NOT_EXIST MESSAGE_FRAGMENT -- command...
expect_exit() {
  local code=$1 out=$2 fragment=$3
  shift 4
  local err
  err=$("$@" 2>&1 >/dev/null)
  local rc=$?
  if [ "$rc" != "$code" ]; then fail "$* exited $rc, expected $code: $err"; return; fi
  if [ -n "$fragment" ] && ! grep -qF -- "$fragment" <<<"$err"; then
    fail "$*: message lacks '$fragment': $err"; return
  fi
  if [ -n "$out" ] && [ "$out" != "-" ] && [ -e "$out" ]; then fail "$*: left output $out behind"; return; fi
  if ls -a "$(dirname "${out:-$WORK/x}")" 2>/dev/null | grep -q '\.tmp'; then fail "$*: left a temporary file"; return; fi
  pass
}

finish() {
  echo "$PASSES passed, $FAILS failed"
  [ "$FAILS" = 0 ]
}

# A free TCP port on loopback (the kernel's choice; a test binds it right after).
free_port() {
  /usr/bin/python3 -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])'
}

# start_redis [extra redis-server options...]: the suite's redis-server when .ci/run started one
# (ROBUS_TEST_REDIS_PORT; this test then keeps to its own key prefix), else a private one on a
# free loopback port, no persistence, stopped when the test exits. Sets REDIS_PORT and REDIS_URL.
start_redis() {
  trap 'kill $REDIS_PID $ARM_SIM_PID 2>/dev/null; wait $REDIS_PID 2>/dev/null; rm -rf "$WORK"' EXIT
  if [ -n "${ROBUS_TEST_REDIS_PORT:-}" ] && [ $# = 0 ]; then
    REDIS_PORT=$ROBUS_TEST_REDIS_PORT
    REDIS_URL="redis://127.0.0.1:$REDIS_PORT/t$$"
    return
  fi
  REDIS_PORT=$(free_port)
  redis-server --port "$REDIS_PORT" --bind 127.0.0.1 --save '' --appendonly no --daemonize no \
    --loglevel warning --dir "$WORK" "$@" >"$WORK/redis.log" 2>&1 &
  REDIS_PID=$!
  for _ in $(seq 100); do
    redis-cli -p "$REDIS_PORT" ${REDISCLI_AUTH:+--no-auth-warning} ping >/dev/null 2>&1 && break
    sleep 0.05
  done
  REDIS_URL="redis://127.0.0.1:$REDIS_PORT"
}
REDIS_PID=
ARM_SIM_PID=

# start_arm_sim NAME [arm-sim options...]: arm-sim on REDIS_URL in the background, its ready line
# in $WORK/NAME.ready, its log in $WORK/NAME.log; waits until it serves.
start_arm_sim() {
  local name=$1
  shift
  rm -f "$WORK/$name.ready"
  "$BIN/arm-sim" --redis "$REDIS_URL" -o "$WORK/$name.ready" "$@" 2>"$WORK/$name.log" &
  ARM_SIM_PID=$!
  for _ in $(seq 200); do
    [ -s "$WORK/$name.ready" ] && return 0
    kill -0 $ARM_SIM_PID 2>/dev/null || break
    sleep 0.05
  done
  echo "arm-sim did not start: $(cat "$WORK/$name.log")"
  return 1
}

# stop_arm_sim: SIGTERM, then wait for its summary to be written.
stop_arm_sim() {
  kill -TERM $ARM_SIM_PID 2>/dev/null
  wait $ARM_SIM_PID 2>/dev/null
  ARM_SIM_PID=
}
