#!/usr/bin/env bash
# The executables from the outside, on bad input: exit 2 (docs/services.md: bad flag or configuration)
# and a message that names the bad value; and the MTi emulator stops on SIGINT while nobody reads it.
# cdcr-sim's own checks are in tools/sim/test/cli_test.sh.
bin="$1"
source "$(dirname "$0")/checks.sh"

domain=231   # never reached: every case fails before a participant exists

expect_usage "supervisor --at-cycle -5" "'-5'" "$bin/cdcr-supervisor" run circle --domain $domain --at-cycle -5
expect_usage "supervisor --timeout-s 0" "0 must be > 0" "$bin/cdcr-supervisor" status --domain $domain --timeout-s 0
expect_usage "supervisor --duration-s abc" "'abc' is not a number" \
  "$bin/cdcr-supervisor" run circle --domain $domain --duration-s abc

printf 'anything: 1\n' > "$tmp/any.yaml"
expect_usage "recorder --config" "--config" \
  "$bin/cdcr-recorder" --domain $domain --config "$tmp/any.yaml" --out "$tmp/r.mcap"
"$bin/cdcr-recorder" --help > "$tmp/help.txt" 2>&1
check "recorder --help offers no --config (it reads none)" "! grep -q -- '--config' '$tmp/help.txt'"
expect_usage "recorder --duration-s nan" "nan is not a finite number" \
  "$bin/cdcr-recorder" --domain $domain --duration-s nan --out "$tmp/r.mcap"
check "recorder wrote nothing on bad input" "[ ! -e '$tmp/r.mcap' ]"

expect_usage "CDCR_CLOCK=nosuch" "CDCR_CLOCK" env CDCR_CLOCK=nosuch "$bin/cdcr-controller" --domain $domain
expect_usage "CDCR_LOG_LEVEL=loud" "CDCR_LOG_LEVEL = 'loud'" env CDCR_LOG_LEVEL=loud "$bin/cdcr-controller" --domain $domain

expect_usage "mti emulator --log-level loud" "loud" "$bin/cdcr-mti-emulator" --link "$tmp/mti0" --log-level loud
expect_usage "innfos emulator --current-full-scale 0" "0 must be > 0" \
  "$bin/cdcr-innfos-emulator" --current-full-scale 0

expect_usage "innfos emulator --host nosuchhost" "'nosuchhost' is not an IPv4 address" \
  "$bin/cdcr-innfos-emulator" --port 0 --host nosuchhost
expect_usage "innfos emulator --addresses 1,1" "device id 1 is given twice" \
  "$bin/cdcr-innfos-emulator" --port 0 --addresses 1,1

expect_usage "motor-tool scan --gateway-port 0 (option after the subcommand)" "--gateway-port: Value 0 not in range" \
  "$bin/cdcr-motor-tool" scan --gateway-port 0

expect_usage "bench --filter (" "is not a regular expression" "$bin/cdcr-bench" --quick --skip-loop --skip-study --filter '('
expect_usage "bench --filter nomatch" "matches no micro benchmark" \
  "$bin/cdcr-bench" --quick --skip-loop --skip-study --filter no_such_benchmark_zzz

"$bin/cdcr-controller-profile" --help > "$tmp/out.txt" 2>&1; rc=$?
check "controller-profile --help exits 0 (got $rc)" "[ $rc -eq 0 ]"
check "controller-profile --help says what it does" "grep -q callgrind '$tmp/out.txt'"
expect_usage "controller-profile without CYCLES" "usage:" "$bin/cdcr-controller-profile" pid
expect_usage "controller-profile CYCLES overflow" "must be an integer in 1..1000000000" \
  "$bin/cdcr-controller-profile" pid 99999999999999999999
expect_usage "controller-profile unknown algorithm" "nosuch" "$bin/cdcr-controller-profile" nosuch 10

expect_usage "dds-latency --config" "--config" \
  "$bin/cdcr-dds-latency" --role pub --domain $domain --config "$tmp/any.yaml"
expect_usage "dds-latency --topic ''" "must not be empty" "$bin/cdcr-dds-latency" --role pub --domain $domain --topic ""
expect_usage "dds-latency --writer-profile nosuch" "nosuch" \
  "$bin/cdcr-dds-latency" --role pub --domain $domain --writer-profile nosuch --peer-timeout-s 0.5

"$bin/cdcr-launch" --help > "$tmp/out.txt" 2>&1
check "launch --help does not offer the per-process --config and --identity" \
  "! grep -qE -- '--config|--identity ' '$tmp/out.txt'"
expect_usage "launch --config" "cdcr-launch takes none" "$bin/cdcr-launch" --config "$tmp/any.yaml" --dry-run \
  "$(dirname "$0")/../../deploy/launch/sim_demo.yaml"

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
