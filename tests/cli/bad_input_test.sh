#!/usr/bin/env bash
# The executables from the outside, on bad input: exit 2 (docs/services.md: bad flag or configuration)
# and a message that names the bad value; and the MTi emulator stops on SIGINT while nobody reads it.
# cdcr-sim's own checks are in tools/sim/test/cli_test.sh.
set -u
bin="$1"
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
fail=0
check() { if eval "$2"; then echo "ok: $1"; else echo "FAIL: $1"; fail=1; fi; }
# expect_usage NAME NEEDLE CMD...: CMD exits 2 and its stderr+stdout contain NEEDLE.
expect_usage() {
  local name="$1" needle="$2"; shift 2
  timeout 20 "$@" > "$tmp/out.txt" 2>&1; local rc=$?
  check "$name exits 2 (got $rc)" "[ $rc -eq 2 ]"
  if grep -qF -- "$needle" "$tmp/out.txt"; then echo "ok: $name names $needle"
  else echo "FAIL: $name does not name $needle:"; sed 's/^/  | /' "$tmp/out.txt"; fail=1; fi
}

domain=231   # never reached: every case fails before a participant exists

expect_usage "supervisor --at-cycle -5" "'-5'" "$bin/cdcr-supervisor" run circle --domain $domain --at-cycle -5
expect_usage "supervisor --timeout-s 0" "0 must be > 0" "$bin/cdcr-supervisor" status --domain $domain --timeout-s 0
expect_usage "supervisor --duration-s abc" "'abc' is not a number" \
  "$bin/cdcr-supervisor" run circle --domain $domain --duration-s abc

printf 'anything: 1\n' > "$tmp/any.yaml"
expect_usage "recorder --config" "reads no configuration file" \
  "$bin/cdcr-recorder" --domain $domain --config "$tmp/any.yaml" --out "$tmp/r.csv"
expect_usage "recorder --duration-s nan" "nan is not a finite number" \
  "$bin/cdcr-recorder" --domain $domain --duration-s nan --out "$tmp/r.csv"
check "recorder wrote nothing on bad input" "[ ! -e '$tmp/r.csv' ]"

expect_usage "CDCR_CLOCK=nosuch" "CDCR_CLOCK" env CDCR_CLOCK=nosuch "$bin/cdcr-controller" --domain $domain

expect_usage "mti emulator --log-level loud" "loud" "$bin/cdcr-mti-emulator" --link "$tmp/mti0" --log-level loud
expect_usage "innfos emulator --current-full-scale 0" "0 must be > 0" \
  "$bin/cdcr-innfos-emulator" --current-full-scale 0

# Nobody opens the pty: the stream stalls. SIGINT must still stop it (it used to hang, 8 runs of 8).
"$bin/cdcr-mti-emulator" --link "$tmp/mti1" --initial-rate 2000 --base-rate 2000 --log-level warn &
pid=$!
for _ in $(seq 1 50); do [ -L "$tmp/mti1" ] && break; sleep 0.1; done
check "mti emulator made its link" "[ -L '$tmp/mti1' ]"
sleep 1   # the pty's buffer is full after ~30 ms at 2 kHz
kill -INT $pid
for _ in $(seq 1 100); do kill -0 $pid 2> /dev/null || break; sleep 0.1; done
if kill -0 $pid 2> /dev/null; then
  check "mti emulator stops on SIGINT while its stream stalls" "false"
  kill -KILL $pid
fi
wait $pid; rc=$?
check "mti emulator exits 0 on SIGINT (got $rc)" "[ $rc -eq 0 ]"
check "mti emulator removed its link" "[ ! -e '$tmp/mti1' ]"
exit $fail
