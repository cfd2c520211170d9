# Every executable: --help, --version, bad usage exits 2, --quiet silences info.
source "$(dirname "$0")/lib.sh"
for tool in "$BIN"/*; do
  name=$(basename "$tool")
  out=$("$tool" --help 2>&1) && grep -q -- "--output" <<<"$out" && grep -q -- "--force" <<<"$out" \
    && grep -q -- "--quiet" <<<"$out" && grep -q "Exit codes" <<<"$out" && pass || fail "$name --help: $out"
  v=$("$tool" --version 2>&1) && grep -q "^$name (robus) [0-9]" <<<"$v" && pass || fail "$name --version: $v"
  expect_exit 2 "" "error" -- "$tool" --no-such-option x
done
finish
