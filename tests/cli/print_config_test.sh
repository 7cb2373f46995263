#!/usr/bin/env bash
# Every configured service's --print-config: exit 0 without starting anything, the configuration it
# would run with (a --config file's values included) as a file that, given back as --config, prints
# the same text; a bad file still exits 2 naming the key.
bin="$1"
source "$(dirname "$0")/checks.sh"
export CDCR_DOMAIN=232   # never reached: --print-config exits before a participant exists

printf 'controllers:\n  pid: {kp_per_s2: 27.0}\n  allocation: {pretension_N: 2.5}\nrig: {spool_radius_m: 0.02}\n' > "$tmp/given.yaml"
for exe in cdcr-plant cdcr-motor-bridge cdcr-imu-estimator cdcr-controller cdcr-imu-driver cdcr-supervisor; do
  timeout -k 5 20 "$bin/$exe" --print-config --config "$tmp/given.yaml" > "$tmp/$exe.yaml" 2> "$tmp/$exe.err"
  rc=$?
  check "$exe --print-config exits 0 (got $rc)" "[ $rc -eq 0 ]"
  [ "$exe" = cdcr-imu-driver ] ||   # its one section holds no rig constant
    check "$exe prints the given rig constant under rig:" "grep -q '^  spool_radius_m: 0.02 ' '$tmp/$exe.yaml'"
  timeout -k 5 20 "$bin/$exe" --print-config --config "$tmp/$exe.yaml" > "$tmp/$exe.again.yaml" 2>&1
  check "$exe reads its print back to the same print" "cmp -s '$tmp/$exe.yaml' '$tmp/$exe.again.yaml'"
done
check "cdcr-controller prints a given gain" "grep -q '^    kp_per_s2: 27.0 ' '$tmp/cdcr-controller.yaml'"
check "cdcr-motor-bridge prints the controllers' floor where it is declared" \
  "grep -q '^    pretension_N: 2.5 ' '$tmp/cdcr-motor-bridge.yaml' && ! grep -q '^  pretension_N' '$tmp/cdcr-motor-bridge.yaml'"
# A bridge-only floor (a file without controllers: the emulated rig's 0) stays the bridge's: a
# controller given the print would refuse a 0 N allocation.
printf 'motor_bridge: {pretension_N: 0.0}\n' > "$tmp/bridge_only.yaml"
"$bin/cdcr-motor-bridge" --print-config --config "$tmp/bridge_only.yaml" > "$tmp/bridge_only.out" 2>&1
check "cdcr-motor-bridge prints a bridge-only floor in its own section" \
  "grep -q '^  pretension_N: 0.0' '$tmp/bridge_only.out' && ! grep -q '^controllers:' '$tmp/bridge_only.out'"

printf 'controller_service: {period_s: 5}\n' > "$tmp/bad.yaml"
expect_usage "cdcr-controller --print-config with a bad file" "controller_service.period_s = 5 is outside [1e-05, 0.1]" \
  "$bin/cdcr-controller" --print-config --config "$tmp/bad.yaml"
exit $fail
