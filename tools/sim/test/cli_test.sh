#!/usr/bin/env bash
# cdcr-sim from the outside: --help, exit codes for bad input, the --json schema, --out figures.
sim="$1"
source "$(dirname "$0")/../../../tests/cli/checks.sh"

"$sim" --help > "$tmp/help.txt"; rc=$?
check "--help exits 0" "[ $rc -eq 0 ]"
check "--help lists --json" "grep -q -- '--json' '$tmp/help.txt'"

"$sim" --controller nonsense --no-progress > /dev/null 2> "$tmp/err.txt"; rc=$?
check "unknown controller exits 2" "[ $rc -eq 2 ]"
check "unknown controller is named" "grep -q nonsense '$tmp/err.txt'"

printf 'study:\n  duraton_s: 3\n' > "$tmp/typo.yaml"
"$sim" --config "$tmp/typo.yaml" --no-progress > /dev/null 2> "$tmp/err.txt"; rc=$?
check "unknown config key exits 2" "[ $rc -eq 2 ]"
check "unknown config key is named" "grep -q duraton_s '$tmp/err.txt'"

printf 't_s,x_m,y_m,z_m\n0,0.01,0,0.29\nzero,0.02,0,0.29\n' > "$tmp/bad.csv"
"$sim" --trajectory "$tmp/bad.csv" --no-progress > /dev/null 2> "$tmp/err.txt"; rc=$?
check "bad waypoint file exits 2" "[ $rc -eq 2 ]"
check "bad waypoint file names line 3" "grep -q 'bad.csv:3:' '$tmp/err.txt'"

# Bad flags and limits: exit 2 (not CLI11's own 105/109), named, and before any run (no table).
bad_input() {   # NAME NEEDLE ARGS...
  expect_usage "$1" "$2" "$sim" "${@:3}" --no-progress
  check "$1 runs nothing" "! grep -q 'Table' '$tmp/out.txt'"
}
bad_input "unknown flag" "--nosuch" --nosuch
bad_input "zero period" "0 must be > 0" --period 0
bad_input "duration not a number" "'abc' is not a number" --duration abc
bad_input "duration above the limit" "1000000000 s is above the limit 3600 s" --duration 1e9
bad_input "period longer than the run" "10 s is longer than the run" --period 10 --duration 0.2
bad_input "unwritable --json" "directory /proc/nonexistent_cdcr_dir cannot be created" --json /proc/nonexistent_cdcr_dir/x.json
bad_input "missing waypoint file" "/nonexistent_cdcr.csv" --trajectory /nonexistent_cdcr.csv
bad_input "unknown plant" "nonsense" --plant nonsense
bad_input "empty plant" "--plant" --plant ""
bad_input "nominal plant under water" "condition 'water' is not available" --plant nominal --condition water
bad_input "nominal plant, estimate feedback" "feedback 'estimate' is not available" --plant nominal --feedback estimate
bad_input "nominal plant, headline scenario" "condition 'water' is not available" --plant nominal --scenario headline
printf 'nominal_plant:\n  max_substep_s: 0.5\n' > "$tmp/substep.yaml"
bad_input "nominal plant substep above its limit" "max_substep_s = 0.5 must be in [1e-6, 1e-3] s" --config "$tmp/substep.yaml"

# The nominal plant at the paper's setting: both tables, and the paper's means beside ours.
"$sim" --plant nominal --scenario paper --controller fnitsmc,ann-fnitsmc --no-progress --json "$tmp/n.json" \
  > "$tmp/nominal.txt" 2>&1; rc=$?
check "nominal plant, paper setting exits 0" "[ $rc -eq 0 ]"
check "nominal plant tables are marked" "grep -q 'Table I: circle (eq. 35) | air | truth feedback | control period 0.05 s | nominal plant' '$tmp/nominal.txt' && grep -q 'Table II: spiral (eq. 36) | air | truth feedback | control period 0.05 s | nominal plant' '$tmp/nominal.txt'"
check "the paper's means are printed beside ours" "grep -q \"nominal plant | air | truth feedback | control period 0.05 s | the paper's setting\" '$tmp/nominal.txt' && grep -Eq '^  circle, paper +0.1093 +0.1437 +0.1846' '$tmp/nominal.txt' && grep -Eq '^  spiral, paper +0.1119 +0.1201 +0.1795' '$tmp/nominal.txt'"
check "json names the plant" "python3 -c \"import json,sys; r=json.load(open('$tmp/n.json'))['runs']; assert len(r)==4 and all(x['plant']=='nominal' for x in r), r\""

"$sim" --controller pid,fnitsmc --trajectory spiral --condition water --feedback truth --period 0.001 \
  --duration 1 --no-progress --json "$tmp/new/s.json" --out "$tmp/fig" > "$tmp/out.txt"; rc=$?
check "small study exits 0" "[ $rc -eq 0 ]"
check "table printed" "grep -q 'Table II: spiral' '$tmp/out.txt'"
check "--json creates its missing folder (as --out)" "[ -f '$tmp/new/s.json' ]"
check "json has the schema" "python3 - '$tmp/new/s.json' <<'PY'
import json, sys
runs = json.load(open(sys.argv[1]))['runs']
keys = {'controller','trajectory','condition','feedback','period_s','mean_abs_error_cm','peak_error_cm',
        'variance_cm2','rms_error_cm','convergence_time_s','control_tv'}
assert len(runs) == 2, runs
for r in runs:
    assert keys <= set(r), set(keys) - set(r)
    assert r['condition'] == 'water' and r['feedback'] == 'truth' and r['trajectory'] == 'spiral'
    assert r['mean_abs_error_cm'] > 0
assert {r['controller'] for r in runs} == {'pid', 'fnitsmc'}
est = json.load(open(sys.argv[1]))['estimation']
assert {e['signal'] for e in est} == {'varying_frequency', 'varying_amplitude'}
for e in est:
    assert 0 < e['rbf_band'] < e['bpnn_band'], e   # the paper's claim: the RBF band is the narrower
PY"
check "figures written" "[ -s '$tmp/fig/spiral_water_truth_1000Hz_path.png' ] && [ -s '$tmp/fig/spiral_water_truth_1000Hz_error.png' ] && [ -s '$tmp/fig/spiral_water_truth_1000Hz_control.png' ]"
check "estimation figures written" "[ -s '$tmp/fig/estimation_varying_frequency.png' ] && [ -s '$tmp/fig/estimation_varying_amplitude.png' ]"
gp="$tmp/fig/spiral_water_truth_1000Hz.gp"
check "every axis of the path figure has its unit" "grep -q \"xlabel 'x (cm)'\" '$gp' && grep -q \"ylabel 'y (cm)'\" '$gp' && grep -q \"zlabel 'z (cm)'\" '$gp'"
check "the x-y projection has equal axes" "grep -q 'size ratio -1' '$gp'"
check "the desired path is a solid line of every sample" "grep -q \"using 2:3 with lines lw 2 lc rgb 'black' title 'desired'\" '$gp' && ! grep -q 'dt 2 lc .black' '$gp'"
check "one colour per controller in every figure (pid purple, fnitsmc orange)" "[ \$(grep -o \"lc rgb '#9467bd' title 'pid'\" '$gp' | wc -l) -eq 3 ] && [ \$(grep -o \"lc rgb '#ff7f0e' title 'fnitsmc'\" '$gp' | wc -l) -eq 3 ] && ! grep -q \"#ff7f0e' title 'pid'\" '$gp'"
check "the legend once in the tension panels" "[ \$(grep -c \"set key off\" '$gp') -eq 3 ]"
check "the estimation figure's axes say what they show" "grep -q 'f(t) (the test signal, dimensionless)' '$tmp/fig/estimation_varying_frequency.gp'"
check "csv written" "[ \$(wc -l < '$tmp/fig/spiral_water_truth_1000Hz_pid.csv') -gt 1000 ]"
exit $fail
