# Sourced by the command-line tests (tests/cli/bad_input_test.sh, tools/sim/test/cli_test.sh):
# a scratch directory $tmp removed on exit, `check`, `expect_usage`, and $fail for the exit code.
set -u
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
fail=0
# check NAME SHELL-CONDITION
check() { if eval "$2"; then echo "ok: $1"; else echo "FAIL: $1"; fail=1; fi; }
# expect_usage NAME NEEDLE CMD...: CMD exits 2 (bad flag or configuration) and its stderr+stdout,
# left in $tmp/out.txt, contain NEEDLE.
expect_usage() {
  local name="$1" needle="$2"; shift 2
  timeout -k 5 20 "$@" > "$tmp/out.txt" 2>&1; local rc=$?   # -k: a hung process ignores SIGTERM too
  check "$name exits 2 (got $rc)" "[ $rc -eq 2 ]"
  if grep -qF -- "$needle" "$tmp/out.txt"; then echo "ok: $name names $needle"
  else echo "FAIL: $name does not name $needle:"; sed 's/^/  | /' "$tmp/out.txt"; fail=1; fi
}
