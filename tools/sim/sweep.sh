#!/usr/bin/env bash
# The tuning evidence behind docs/study.md, reproducible: under water, 1 kHz, truth feedback, both
# trajectories, the mean and peak tracking error for
#   - the PID baseline's pole placement (triple pole at -omega),
#   - the integral gain phi1 = phi2 of FNITSMC and ANN-FNITSMC (the paper's 15, and smaller), and their
#     reaching gain k_m at the two smallest,
#   - the ANN's adaptation gain eta_f and its RBF width,
#   - TSMC's beta1 (weight of sig(e)^(m/n)), switching gain k_n and beta2, and beta1 in the paper's
#     setting too (air, 0.05 s), since one set of gains serves every run,
#   - the collocated feedback's correction (docs/feedback.md) and the ANN's input and its scaling.
# Usage: tools/sim/sweep.sh [path/to/cdcr-sim]   (default build/bin/cdcr-sim)
set -euo pipefail
sim="${1:-build/bin/cdcr-sim}"
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT

run() {  # name controllers yaml [scenario, default headline]
  printf '%s\n' "$3" > "$tmp/c.yaml"
  "$sim" --scenario "${4:-headline}" --controller "$2" --config "$tmp/c.yaml" --no-progress --log-level error \
    --json "$tmp/r.json" > /dev/null
  python3 - "$1" "$tmp/r.json" <<'PY'
import json, sys
runs = json.load(open(sys.argv[2]))['runs']
cells = [f"{r['controller']} {r['trajectory']}: mean {r['mean_abs_error_cm']:.3f} peak {r['peak_error_cm']:.3f}" for r in runs]
print(f"{sys.argv[1]:<28}" + " | ".join(cells))
PY
}

echo "PID pole placement (kp = 3 w^2, kd = 3 w, ki = w^3), cm:"
for w in 2 4 6 10; do
  run "  omega = $w rad/s" pid "controllers: {pid: {kp_per_s2: $((3 * w * w)), kd_per_s: $((3 * w)), ki_per_s3: $((w * w * w))}}"
done
echo "FNITSMC and ANN-FNITSMC integral gain phi1 = phi2 (paper: 15), cm:"
for phi in 15 10 5 3; do
  run "  phi = $phi" fnitsmc,ann-fnitsmc \
    "controllers: {fnitsmc: {phi1: $phi, phi2: $phi}, ann-fnitsmc: {phi1: $phi, phi2: $phi}}"
done
echo "FNITSMC and ANN-FNITSMC reaching gain k_m (paper: 20; the phi rows above are k_m = 20), cm:"
for phi in 5 3; do
  for km in 10 30; do
    run "  phi = $phi, k_m = $km" fnitsmc,ann-fnitsmc \
      "controllers: {fnitsmc: {phi1: $phi, phi2: $phi, k_m: $km}, ann-fnitsmc: {phi1: $phi, phi2: $phi, k_m: $km}}"
  done
done
echo "ANN-FNITSMC adaptation gain eta_f (phi = 15, the paper's), cm:"
for eta in 0.0 0.005 0.05 0.5; do
  run "  eta_f = $eta" ann-fnitsmc "controllers: {ann-fnitsmc: {eta_f: $eta}}"
done
echo "ANN-FNITSMC adaptation gain eta_f at phi = 5 (FNITSMC at phi = 5: the phi = 5 row above), cm:"
for eta in 0.001 0.005 0.02; do
  run "  eta_f = $eta" ann-fnitsmc "controllers: {ann-fnitsmc: {phi1: 5, phi2: 5, eta_f: $eta}}"
done
echo "ANN-FNITSMC RBF width (paper: 10; eta_f = 0.005), cm:"
for width in 10 2 1; do
  run "  rbf_width = $width" ann-fnitsmc "controllers: {ann-fnitsmc: {rbf_width: $width}}"
done
echo "TSMC beta1 and k_n (default 3 and the paper's 5; 10 was our untuned first choice), cm:"
for b1 in 10 6 5 4 3 1; do
  run "  beta1 = $b1, k_n = 5" tsmc "controllers: {tsmc: {beta1: $b1}}"
done
run "  beta1 = 3, k_n = 1" tsmc "controllers: {tsmc: {beta1: 3, k_n: 1}}"
for b2 in 0.03 0.3; do
  run "  beta1 = 3, beta2 = $b2" tsmc "controllers: {tsmc: {beta1: 3, beta2: $b2}}"
done
echo "TSMC beta1 in the paper's setting (air, 0.05 s: --scenario paper), cm:"
for b1 in 5 4 3; do
  run "  beta1 = $b1" tsmc "controllers: {tsmc: {beta1: $b1}}" paper
done
echo "Collocated feedback: the correction's time constant tau and order (default 0.5 s, first order), cm:"
for fb in "0.2 1" "0.5 1" "1.0 1" "0.5 2" "1.0 2"; do
  set -- $fb
  run "  tau = $1 s, order $2" fnitsmc,ann-fnitsmc "feedback: {correction_time_constant_s: $1, correction_order: $2}"
done
run "  loop on the tip alone" fnitsmc,ann-fnitsmc "feedback: {collocated: false}"
echo "ANN-FNITSMC's input (the paper's: raw error, width 10), normalised by rbf_input_scale, cm:"
run "  error, scale 0.1 cm | 1 cm/s, w 2, eta 2" ann-fnitsmc \
  "controllers: {ann-fnitsmc: {rbf_input: error, rbf_input_scale: [0.1, 0.1, 0.1, 1, 1, 1], rbf_width: 2, eta_f: 2}}"
for eta in 0.05 0.5 2; do
  run "  state, w 1, eta $eta" ann-fnitsmc \
    "controllers: {ann-fnitsmc: {rbf_input: state, rbf_input_scale: [1, 1, 4, 1, 1, 4], rbf_width: 1, eta_f: $eta}}"
done
