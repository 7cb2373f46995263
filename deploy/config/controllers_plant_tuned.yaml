# The paper's controllers re-tuned to this plant (docs/study.md): the only change is the integral gains
# phi1 = phi2 of FNITSMC and ANN-FNITSMC, from the paper's 15 to 5, the same for both. With 15, the
# integral of lambda2(e_dot) = |e_dot|^(1/5) (a near-relay on the tip's velocity) excites the plant's
# second bending mode; with 5 the under-water errors drop from 1.23 to 0.46 cm (circle) and from 0.54
# to 0.49 cm (spiral) for FNITSMC (tools/sim/sweep.sh). Every other gain stays the
# paper's (or the documented default). Use: cdcr-sim --config deploy/config/controllers_plant_tuned.yaml
controllers:
  fnitsmc:
    phi1: 5.0
    phi2: 5.0
  ann-fnitsmc:
    phi1: 5.0
    phi2: 5.0
