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
