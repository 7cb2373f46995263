#!/usr/bin/env python3
"""40-digit reference for the nominal model's K_hat(a, a_dot) a_dot at one state (default parameters).

Evaluates the same equations as model/nominal_model.cpp and controller/nominal_dynamics.cpp, but with
mpmath at 40 significant digits and every derivative (J, J_dot q_dot) taken by mpmath.diff, so that it
settles which of the two double-precision paths is right where they disagree (near the model's
1e-3 rad series switch, see controller/test/nominal_dynamics_test.cpp).

usage: task_dynamics_reference.py THETA_X THETA_Y L THETA_X_DOT THETA_Y_DOT L_DOT   (rad, m, rad/s, m/s)
Prints K_hat a_dot in N. Needs python3-mpmath. Exit codes: 0 ok, 2 bad arguments.
"""
import sys

try:
    import mpmath as mp
except ImportError:
    print("task_dynamics_reference.py: needs mpmath (apt-get install python3-mpmath)", file=sys.stderr)
    sys.exit(2)

if len(sys.argv) != 7 or sys.argv[1] in ("-h", "--help"):
    print(__doc__)
    sys.exit(0 if len(sys.argv) == 2 else 2)
mp.mp.dps = 40
try:
    args = [mp.mpf(a) for a in sys.argv[1:]]
except (ValueError, TypeError) as e:
    print(f"task_dynamics_reference.py: not a number among {sys.argv[1:]}: {e}", file=sys.stderr)
    sys.exit(2)
q, qd = args[:3], args[3:]

# model::NominalParams defaults.
n = 6
m = mp.mpf("0.11") / n
r, motor_inertia, spool, motor_friction = mp.mpf("0.025"), mp.mpf("1e-3"), mp.mpf("0.015"), mp.mpf("0.02")
bending_damping, axial_damping = mp.mpf("0.01"), mp.mpf("2")


def point(qq, f):
    ux, uy, length = f * qq[0], f * qq[1], f * qq[2]
    t = mp.sqrt(ux**2 + uy**2)
    c0 = mp.sin(t) / t if t != 0 else mp.mpf(1)
    c1 = (1 - mp.cos(t)) / t**2 if t != 0 else mp.mpf(1) / 2
    return mp.matrix([length * ux * c1, length * uy * c1, length * c0])


def jacobian(qq, f):
    jac = mp.matrix(3, 3)
    for j in range(3):
        for i in range(3):
            jac[i, j] = mp.diff(lambda x: point([x if k == j else qq[k] for k in range(3)], f)[i], qq[j])
    return jac


def bias(f):  # J_dot q_dot = d^2/ds^2 p(q + s q_dot)
    return mp.matrix([mp.diff(lambda s: point([q[k] + s * qd[k] for k in range(3)], f)[i], 0, 2) for i in range(3)])


cable = mp.matrix([[-r, 0, 1], [0, -r, 1], [r, 0, 1], [0, r, 1]])
mass = motor_inertia / spool**2 * cable.T * cable
coriolis = mp.matrix(3, 1)
for k in range(1, n + 1):
    f = mp.mpf(k) / n
    jk = jacobian(q, f)
    mass += m * jk.T * jk
    coriolis += m * jk.T * bias(f)  # point masses: C q_dot = sum m J^T J_dot q_dot
damping = motor_friction / spool**2 * cable.T * cable
damping[0, 0] += bending_damping
damping[1, 1] += bending_damping
damping[2, 2] += axial_damping
jac_inv = jacobian(q, 1) ** -1
k_hat = jac_inv.T * (coriolis + damping * mp.matrix(qd) - mass * jac_inv * bias(1))
print(" ".join(mp.nstr(k_hat[i], 17) for i in range(3)))
