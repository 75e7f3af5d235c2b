"""Derive the aerial-manipulator dynamics (6.25)-(6.44) with sympy and write them as code.

Run from the repository root:

    python tools/derive_manipulator.py

It writes ``src/cooplift/models/_manipulator_generated.py`` (plain Python functions, which
models/manipulator.py compiles; no sympy at run time) and then checks the written functions
against this derivation and against the block formulas (6.31)-(6.36) at random configurations.
It takes under a minute.

The derivation, step by step (equation numbers of thesis chapter 6):

1. Coordinates q = [p, Phi, eta] (6.1) with Phi = (phi, theta, psi), the project's order
   (ZYX, as in Ch. 2), not the [psi, theta, phi] printed in (6.1).
2. R(Phi) = Rz(psi) Ry(theta) Rx(phi) as in ``cooplift.geometry.euler_to_R`` (2.11); the
   body-rate map Q = R^T T of (6.4).
3. Joint j turns about the unit axis a_j (a parameter, in the frame of its parent link at
   eta = 0): R_c1 = Rot(a_1, eta_1), R_c2 = R_c1 Rot(a_2, eta_2) (Rodrigues). Links hang
   along -z of their frame at eta = 0; link j has length l_j, its centre of mass in the middle.
4. Link centres of mass in the body frame, r_j (6.5), and their Jacobians (6.6)-(6.7).
5. Kinetic energy (6.27)-(6.29). Every body's velocity is written in the quadrotor body
   frame (v_b = R^T p', omega_b = Q Phi'); the energy is frame independent, and this keeps the
   expressions small. M(q) is read off the quadratic form (6.30): for each body,
   M += J_v^T m J_v + J_w^T (R I R^T) J_w with v = J_v q', omega = J_w q'.
6. Potential energy (6.37)-(6.40), gravity vector G = dU/dq (6.44).
7. dM/dq_k for the Christoffel symbols (6.43); the Coriolis matrix itself is assembled from
   these partials in ``cooplift.models.manipulator.coriolis_matrix``, literally as (6.42)-(6.43).
"""

from __future__ import annotations

import importlib
import sys
import time
from pathlib import Path

import numpy as np
import sympy as sp

ROOT = Path(__file__).resolve().parents[1]
TARGET = ROOT / "src" / "cooplift" / "models" / "_manipulator_generated.py"

# The flat parameter array; ``cooplift.models.manipulator`` reads its indices from this tuple.
PARAM_NAMES = (
    "m_b",                      # quadrotor mass [kg]
    "I_bx", "I_by", "I_bz",     # quadrotor principal inertia, body frame [kg m^2]
    "m_1", "m_2",               # link masses [kg]
    "l_1", "l_2",               # link lengths [m]
    "I_1x", "I_1y", "I_1z",     # link 1 principal inertia about its centre of mass, link frame
    "I_2x", "I_2y", "I_2z",     # link 2 likewise [kg m^2]
    "a_1x", "a_1y", "a_1z",     # joint 1 unit axis, quadrotor body frame
    "a_2x", "a_2y", "a_2z",     # joint 2 unit axis, link-1 frame (= body frame at eta_1 = 0)
    "P_c1x", "P_c1y", "P_c1z",  # joint 1 position in the body frame, P_c1 of (6.12) [m]
    "g",                        # gravity [m/s^2]
    "d",                        # rotor distance from the centre, (6.45) [m]
    "c",                        # yaw moment per unit rotor force c = k_m / k_f, (6.45) [m]
)

q = sp.Matrix(sp.symbols("q0:8", real=True))
q_dot = sp.Matrix(sp.symbols("qd0:8", real=True))
par = dict(zip(PARAM_NAMES, sp.symbols(PARAM_NAMES, real=True)))
phi, theta, psi = q[3], q[4], q[5]
eta = q[6:8, :]
E3 = sp.Matrix([0, 0, 1])


def hat(w):
    """Skew matrix (6.11)."""
    return sp.Matrix([[0, -w[2], w[1]], [w[2], 0, -w[0]], [-w[1], w[0], 0]])


def axis_rotation(a, angle):
    """Rodrigues' formula for a unit axis a."""
    return sp.eye(3) + sp.sin(angle) * hat(a) + (1 - sp.cos(angle)) * hat(a) * hat(a)


def vec(prefix):
    return sp.Matrix([par[prefix + "x"], par[prefix + "y"], par[prefix + "z"]])


# Step 2: attitude (2.11) and the Euler-rate maps (6.3)-(6.4).
Rx = axis_rotation(sp.Matrix([1, 0, 0]), phi)
Ry = axis_rotation(sp.Matrix([0, 1, 0]), theta)
Rz = axis_rotation(sp.Matrix([0, 0, 1]), psi)
R = Rz * Ry * Rx
T = sp.Matrix.hstack(Rz * Ry * sp.Matrix([1, 0, 0]), Rz * sp.Matrix([0, 1, 0]), E3)
Q = sp.simplify(R.T * T)

# Step 3-4: the arm in the body frame.
a1, a2, P_c1 = vec("a_1"), vec("a_2"), vec("P_c1")
l1, l2, m_b, m1, m2 = par["l_1"], par["l_2"], par["m_b"], par["m_1"], par["m_2"]
R_c1 = axis_rotation(a1, eta[0])
R_c2 = R_c1 * axis_rotation(a2, eta[1])
r1 = P_c1 + R_c1 * sp.Matrix([0, 0, -l1 / 2])
r2 = P_c1 + R_c1 * sp.Matrix([0, 0, -l1]) + R_c2 * sp.Matrix([0, 0, -l2 / 2])
J_v1, J_v2 = r1.jacobian(eta), r2.jacobian(eta)
J_w1 = sp.Matrix.hstack(a1, sp.zeros(3, 1))
J_w2 = sp.Matrix.hstack(a1, R_c1 * a2)
I_b = sp.diag(par["I_bx"], par["I_by"], par["I_bz"])
I_1 = sp.diag(par["I_1x"], par["I_1y"], par["I_1z"])
I_2 = sp.diag(par["I_2x"], par["I_2y"], par["I_2z"])

# Step 5: body-frame velocities of the three bodies, linear in q_dot.
v_b = R.T * q_dot[0:3, :]
omega_b = Q * q_dot[3:6, :]
eta_dot = q_dot[6:8, :]
bodies = (  # (linear velocity, angular velocity, mass, inertia in the body frame)
    (v_b, omega_b, m_b, I_b),
    (v_b + hat(omega_b) * r1 + J_v1 * eta_dot, omega_b + J_w1 * eta_dot, m1, R_c1 * I_1 * R_c1.T),
    (v_b + hat(omega_b) * r2 + J_v2 * eta_dot, omega_b + J_w2 * eta_dot, m2, R_c2 * I_2 * R_c2.T),
)
M = sp.zeros(8, 8)
for v, w, m, inertia in bodies:
    Jv, Jw = v.jacobian(q_dot), w.jacobian(q_dot)
    M += m * Jv.T * Jv + Jw.T * inertia * Jw

# Step 6: potential energy (6.40) and gravity vector (6.44).
p = q[0:3, :]
U = par["g"] * (m_b * E3.dot(p) + m1 * E3.dot(p + R * r1) + m2 * E3.dot(p + R * r2))
G = sp.Matrix([sp.diff(U, qk) for qk in q])

# Step 7: the configuration enters M only through the angles (q[3:8]).
ANGLES = range(3, 8)
UPPER = [(i, j) for i in range(8) for j in range(i, 8)]


def _printer(expr):
    return sp.pycode(expr, fully_qualified_modules=True)


def emit_function(name, doc, outputs, shape):
    """Source of one function that fills an array of ``shape`` from (index, expr) pairs."""
    t0 = time.time()
    replacements, reduced = sp.cse([e for _, e in outputs], symbols=sp.numbered_symbols("x"))
    print(f"  {name}: {len(replacements)} subexpressions, cse {time.time() - t0:.0f} s", flush=True)
    used = set().union(*(e.free_symbols for _, e in replacements), *(e.free_symbols for e in reduced))
    # error_model="numpy" as in the rest of the compiled core: no Python exception paths.
    lines = ["", "", f"def {name}(q, params):", f'    """{doc}"""']
    lines += [f"    {s} = q[{i}]" for i, s in enumerate(q) if s in used]
    lines += [f"    {s} = params[{i}]" for i, s in enumerate(par.values()) if s in used]
    lines += [f"    {s} = {_printer(e)}" for s, e in replacements]
    lines.append(f"    out = np.zeros({shape})")
    lines += [f"    out[{', '.join(map(str, idx))}] = {_printer(e)}" for (idx, _), e in zip(outputs, reduced)
              if e != 0]
    # M and its partials are symmetric in (i, j); only the upper triangle was computed above.
    if shape == "(8, 8)":
        lines += ["    for i in range(8):", "        for j in range(i):", "            out[i, j] = out[j, i]"]
    elif shape == "(8, 8, 8)":
        lines += ["    for k in range(8):", "        for i in range(8):", "            for j in range(i):",
                  "                out[k, i, j] = out[k, j, i]"]
    lines.append("    return out")
    return "\n".join(lines)


def write_module():
    print("common-subexpression elimination:", flush=True)
    parts = [
        emit_function(
            "inertia_matrix_generated",
            "Inertia matrix M(q) (6.30)-(6.36), 8x8.",
            [((i, j), M[i, j]) for i, j in UPPER],
            "(8, 8)",
        ),
        emit_function(
            "inertia_matrix_partials_generated",
            "Partials dM[k, i, j] = d m_ij / d q_k of M(q), for the Christoffel symbols (6.43).",
            [((k, i, j), sp.diff(M[i, j], q[k])) for k in ANGLES for i, j in UPPER],
            "(8, 8, 8)",
        ),
        emit_function(
            "gravity_vector_generated",
            "Gravity vector G(q) = dU/dq (6.44) of the potential energy (6.40).",
            [((i,), G[i]) for i in range(8)],
            "8",
        ),
    ]
    header = f'''"""Generated by tools/derive_manipulator.py from the Lagrangian (6.25)-(6.44). Do not edit.

Coordinates ``q = [p (3), phi, theta, psi, eta_1, eta_2]``; ``params`` is the flat array whose
entries are named, in order, by ``PARAM_NAMES``. Plain Python (models/manipulator.py compiles
them; the scenario schema evaluates G without compiling).
"""
# fmt: off
# ruff: noqa

import math

import numpy as np

PARAM_NAMES = {PARAM_NAMES!r}
'''
    TARGET.write_text(header + "\n".join(parts) + "\n")
    print(f"wrote {TARGET.relative_to(ROOT)}")


def thesis_block_inertia(qv, pv):
    """M(q) from the block formulas (6.31)-(6.36), evaluated numerically (an independent check)."""
    subs = {**dict(zip(q, qv)), **dict(zip(par.values(), pv))}
    num = lambda e: np.array(e.subs(subs).evalf(), dtype=float)  # noqa: E731
    Rn, Tn, Qn = num(R), num(T), num(Q)
    masses = (float(m1.subs(subs)), float(m2.subs(subs)))
    rs, Jvs, Jws = (num(r1), num(r2)), (num(J_v1), num(J_v2)), (num(J_w1), num(J_w2))
    Rcs, Is = (num(R_c1), num(R_c2)), (num(I_1), num(I_2))
    hatn = lambda w: np.array([[0, -w[2], w[1]], [w[2], 0, -w[0]], [-w[1], w[0], 0]])  # noqa: E731
    M11 = (float(m_b.subs(subs)) + sum(masses)) * np.eye(3)
    M22, M12, M13, M23, M33 = Qn.T @ num(I_b) @ Qn, np.zeros((3, 3)), np.zeros((3, 2)), np.zeros((3, 2)), 0
    for m, r, Jv, Jw, Rc, I in zip(masses, rs, Jvs, Jws, Rcs, Is):
        S = hatn((Rn @ r).ravel())
        Iw = Rc @ I @ Rc.T
        M22 = M22 + m * Tn.T @ S.T @ S @ Tn + Qn.T @ Iw @ Qn
        M33 = M33 + m * Jv.T @ Jv + Jw.T @ Iw @ Jw
        M12 = M12 - m * S @ Tn
        M13 = M13 + m * Rn @ Jv
        M23 = M23 + Qn.T @ Iw @ Jw - m * Tn.T @ S.T @ Rn @ Jv
    return np.block([[M11, M12, M13], [M12.T, M22, M23], [M13.T, M23.T, M33]])


def check_module():
    sys.path.insert(0, str(ROOT / "src"))
    gen = importlib.import_module("cooplift.models._manipulator_generated")
    geometry = importlib.import_module("cooplift.geometry")
    rng = np.random.default_rng(6)
    f_M = sp.lambdify([q, list(par.values())], M, "numpy")
    f_G = sp.lambdify([q, list(par.values())], G, "numpy")
    worst = 0.0
    for _ in range(3):
        qv = rng.uniform(-1.2, 1.2, 8)
        axes = rng.normal(size=(2, 3))
        axes /= np.linalg.norm(axes, axis=1, keepdims=True)
        pv = np.concatenate([rng.uniform(0.1, 5.0, 14), axes.ravel(), rng.uniform(-0.1, 0.1, 3), [9.81, 0.3, 0.01]])
        M_gen = gen.inertia_matrix_generated(qv, pv)
        worst = max(worst, np.abs(M_gen - f_M(qv, pv)).max(), np.abs(gen.gravity_vector_generated(qv, pv)
                                                                     - f_G(qv, pv).ravel()).max())
        worst = max(worst, np.abs(M_gen - thesis_block_inertia(qv, pv)).max())
        R_num = np.array(R.subs(dict(zip(q, qv))).evalf(), dtype=float)
        worst = max(worst, np.abs(R_num - geometry.euler_to_R(qv[3:6])).max())
    print(f"generated code vs sympy, (6.31)-(6.36) blocks and euler_to_R: max deviation {worst:.1e}")
    assert worst < 1e-10


if __name__ == "__main__":
    if "--check-only" not in sys.argv:
        write_module()
    check_module()
