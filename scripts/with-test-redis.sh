#!/usr/bin/env bash
# Run the test suite (or any command) with one redis-server of its own on a free loopback port,
# exported as ROBUS_TEST_REDIS_PORT: the tests that need Redis use it, each under a key prefix
# of its own (tests/redis_server.h, tests/cli/lib.sh), instead of starting a server each. The
# server is stopped afterwards, however the command ends; a test that left an arm-sim, a
# redis-server or a controller of its own running fails the run. Nothing listens beyond 127.0.0.1.
#
#   scripts/with-test-redis.sh ctest --test-dir build --output-on-failure -j2
set -uo pipefail
[ $# -gt 0 ] || { echo "usage: $0 COMMAND [ARGS...]" >&2; exit 2; }
WORK=$(mktemp -d)
PORT=$(/usr/bin/python3 -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')
redis-server --port "$PORT" --bind 127.0.0.1 --save '' --appendonly no --loglevel warning --dir "$WORK" \
  >"$WORK/redis.log" 2>&1 &
REDIS=$!
trap 'kill $REDIS 2>/dev/null; wait $REDIS 2>/dev/null; rm -rf "$WORK"' EXIT
for _ in $(seq 100); do redis-cli -p "$PORT" ping >/dev/null 2>&1 && break; sleep 0.05; done
redis-cli -p "$PORT" ping >/dev/null || { echo "with-test-redis: redis-server did not start: $(cat "$WORK/redis.log")" >&2; exit 1; }
echo "with-test-redis: redis-server on 127.0.0.1:$PORT for the suite" >&2
# The command runs in a session of its own, so that what its tests leave behind can be found
# (and only that: a demo running beside it is not the suite's).
setsid env ROBUS_TEST_REDIS_PORT="$PORT" "$@" &
SESSION=$!
wait $SESSION
rc=$?
if ! redis-cli -p "$PORT" ping >/dev/null 2>&1; then
  echo "with-test-redis: the suite's redis-server died during the run" >&2
  rc=1
fi
stray=$(pgrep -s "$SESSION")
if [ -n "$stray" ]; then
  echo "with-test-redis: left running by a test: $(ps -o pid=,args= -p $(echo $stray | tr ' ' ','))" >&2
  kill $stray 2>/dev/null
  rc=1
fi
exit $rc
