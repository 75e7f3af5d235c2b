"""Rotors: thrust and drag torque, motor lag, mixing with saturation, rotor and frame drag
(the layouts, the allocation matrix and the mixer: models/rotor_layout.py). The model is
RotorPy's (S. Folk et al., "RotorPy: A Python-based Multirotor Simulator with Aerodynamics
for Education and Research", 2023; ``rotorpy.vehicles.multirotor``, version 1.1.1), written
again for cooplift and checked against it (tests/test_vehicles.py, docs/vehicles.md).

Body frame: z along the rotor axes (thrust up), rotor i at arm r_i from the centre of mass,
spinning at omega_i >= 0 rad/s with direction s_i = +1 or -1: its drag torque on the frame is
s_i k_m omega_i^2 about +z (RotorPy's ``rotor_directions``).

    thrust        T_i = k_eta omega_i^2                                   (N)
    motor         omega_i' = (clip(omega_c,i, omega_min, omega_max) - omega_i) / tau_m
    allocation    [T, M_x, M_y, M_z]^T = A [T_1 ... T_n]^T,
                  A = [[1 ...], [r_y,i ...], [-r_x,i ...], [s_i k_m / k_eta ...]]
    rotor drag    H_i = -omega_i K v_i,   K = diag(k_d, k_d, k_z),  v_i = v_b + w_b x r_i
                  (the blade's H-force, linear in the rotor's airspeed and proportional to
                  omega_i ~ sqrt(T_i): "thrust-dependent"; k_z is the induced-inflow term
                  along the axis), acting at the hub
    flapping      M_flap,i = -k_flap omega_i (v_i x e3)
    frame drag    D = -|v_b| C_D v_b,   C_D = diag(c_Dx, c_Dy, c_Dz)     (parasitic, at the CoM)

v_b is the body's airspeed in the body frame, R^T (v - v_wind).

The hot-path functions (``motor_rates``, ``body_wrench``, ``frame_drag``, ``mix``) are numba
compiled and allocate nothing (tuples out, or written into the caller's array at an offset, as
the other models do); the layouts, the allocation matrix and the mixer are built once, in
numpy (models/rotor_layout.py, which the schema's vehicle checks use without compiling).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ..jit import jit

#: Saturation codes of :func:`mix`: the highest priority the mixer had to give up.
SAT_NONE, SAT_YAW, SAT_ROLL_PITCH, SAT_THRUST = 0, 1, 2, 3


class Rotors(NamedTuple):
    """Every agent's rotor layer in the closed loop (plant.rotor_layer): one vehicle's rotors,
    motors and drag coefficients (vehicles.Vehicle), its mixer, and where an agent's rotor
    speeds are among its states (state.ROTOR_SPEEDS)."""

    at: int                  # offset of the rotor speeds in an agent's plant states
    arms: np.ndarray         # (4, 3) hubs from the centre of mass, body frame (m)
    directions: np.ndarray   # (4,) +1 or -1
    mixer: np.ndarray        # (4, 4) A^+ (mixer_matrix)
    k_eta: float
    k_m: float
    k_d: float
    k_z: float
    k_flap: float
    c_d: tuple               # (3,) frame drag
    tau_m: float
    omega_min: float
    omega_max: float
    aero: int                # 1: rotor drag, flapping and frame drag (body_wrench)
    speeds_feedforward: int  # 1: the loops' feed-forward takes the speeds' thrust
    trim_at: int             # offset of the thrust trim in an agent's states; -1: no trim
    trim_rate: float         # its integral gain (1/s)

    @classmethod
    def of(cls, vehicle, aero: bool, at: int, speeds_feedforward: bool, trim_at: int,
           trim_rate: float) -> "Rotors":
        """The record of a vehicle (vehicles.Vehicle)."""
        return cls(at=at, arms=np.ascontiguousarray(vehicle.arms),
                   directions=np.ascontiguousarray(vehicle.directions),
                   mixer=np.ascontiguousarray(vehicle.mixer()), k_eta=float(vehicle.k_eta),
                   k_m=float(vehicle.k_m), k_d=float(vehicle.k_d), k_z=float(vehicle.k_z),
                   k_flap=float(vehicle.k_flap), c_d=tuple(float(c) for c in vehicle.c_d),
                   tau_m=float(vehicle.tau_m), omega_min=float(vehicle.omega_min),
                   omega_max=float(vehicle.omega_max), aero=int(aero),
                   speeds_feedforward=int(speeds_feedforward), trim_at=int(trim_at),
                   trim_rate=float(trim_rate))


@jit
def motor_rates(y, k, command, tau_m, omega_min, omega_max, out, ko):
    """First-order motors omega_i' = (clip(c_i) - omega_i) / tau_m for the speeds y[k:k+n],
    written to out[ko:ko+n] (n = len(command)): the command is clipped to the speed limits
    (as RotorPy does before integrating), the speeds follow it with time constant tau_m (s)."""
    for i in range(command.shape[0]):
        c = min(max(command[i], omega_min), omega_max)
        out[ko + i] = (c - y[k + i]) / tau_m


@jit
def frame_drag(v_b, c_d):
    """Parasitic drag of the frame D = -|v_b| diag(c_D) v_b (N, body frame) at the CoM."""
    s = np.sqrt(v_b[0] * v_b[0] + v_b[1] * v_b[1] + v_b[2] * v_b[2])
    return (-s * c_d[0] * v_b[0], -s * c_d[1] * v_b[1], -s * c_d[2] * v_b[2])


@jit
def body_wrench(y, k, arms, directions, k_eta, k_m, k_d, k_z, k_flap, c_d, v_b, w_b, aero):
    """Force and moment of the rotors spinning at y[k:k+n] (n = len(arms)) (and, with
    ``aero`` != 0, rotor drag, flapping and frame drag) on the body, both in the body frame:
    (F (3-tuple, N), M (3-tuple, N m)).

    F = sum_i (T_i e3 + H_i) + D,
    M = sum_i [r_i x (T_i e3 + H_i) + s_i k_m omega_i^2 e3 + M_flap,i]   (module docstring)
    """
    Fx = Fy = Fz = 0.0
    Mx = My = Mz = 0.0
    for i in range(arms.shape[0]):
        w = y[k + i]
        rx, ry, rz = arms[i, 0], arms[i, 1], arms[i, 2]
        fx, fy, fz = 0.0, 0.0, k_eta * w * w
        if aero != 0:
            # the hub's airspeed v_i = v_b + w_b x r_i
            vx = v_b[0] + w_b[1] * rz - w_b[2] * ry
            vy = v_b[1] + w_b[2] * rx - w_b[0] * rz
            vz = v_b[2] + w_b[0] * ry - w_b[1] * rx
            fx -= w * k_d * vx
            fy -= w * k_d * vy
            fz -= w * k_z * vz
            # flapping -k_flap w (v_i x e3) = -k_flap w (v_y, -v_x, 0)
            Mx -= k_flap * w * vy
            My += k_flap * w * vx
        Fx += fx
        Fy += fy
        Fz += fz
        Mx += ry * fz - rz * fy
        My += rz * fx - rx * fz
        Mz += rx * fy - ry * fx + directions[i] * k_m * w * w
    if aero != 0:
        D = frame_drag(v_b, c_d)
        Fx += D[0]
        Fy += D[1]
        Fz += D[2]
    return (Fx, Fy, Fz), (Mx, My, Mz)


@jit
def _room(mixer, t, a, M, col, lo, hi):
    """The largest b in [0, 1] with lo <= f_i + b d_i <= hi for every rotor, where
    f_i = t mixer[i, 0] + a (mixer[i, 1] M_x + mixer[i, 2] M_y) is inside the limits and d_i is
    the column ``col`` (1: roll and pitch, 3: yaw) applied to M."""
    b = 1.0
    for i in range(mixer.shape[0]):
        rp = mixer[i, 1] * M[0] + mixer[i, 2] * M[1]
        f = t * mixer[i, 0] + a * rp
        d = rp if col == 1 else mixer[i, 3] * M[2]
        if d > 0.0:
            b = min(b, (hi - f) / d)
        elif d < 0.0:
            b = min(b, (lo - f) / d)
    return max(b, 0.0)


@jit
def mix(T, M, mixer, k_eta, omega_min, omega_max, out):
    """Rotor-speed commands (written to ``out``) for collective thrust T (N) and body moments
    M (N m), and the saturation code (SAT_*).

    Below saturation the rotor thrusts are f = mixer [T, M]^T exactly (A f = [T, M]). Above,
    each rotor's thrust must stay in [k_eta omega_min^2, k_eta omega_max^2] and the mixer
    keeps, in this order of priority:

    1. the collective thrust T, clipped to what the rotors can give along the thrust-only
       direction f_T = mixer [1, 0, 0, 0]^T (SAT_THRUST when clipped);
    2. roll and pitch: f += a mixer [0, M_x, M_y, 0]^T with the largest a in [0, 1], the two
       scaled together so the tilt keeps its direction (SAT_ROLL_PITCH when a < 1);
    3. yaw, dropped first: f += b mixer [0, 0, 0, M_z]^T, the largest b in [0, 1]
       (SAT_YAW when b < 1).

    Then omega_c,i = sqrt(f_i / k_eta). Nothing is allocated: f is recomputed from (t, a, b).
    """
    lo = k_eta * omega_min * omega_min
    hi = k_eta * omega_max * omega_max
    code = SAT_NONE
    # 1. thrust: f = t mixer[:, 0], t the T clipped to the rotors' range along f_T
    tmax = np.inf
    tmin = 0.0
    for i in range(mixer.shape[0]):
        u = mixer[i, 0]
        if u > 0.0:
            tmax = min(tmax, hi / u)
            tmin = max(tmin, lo / u)
    t = min(max(T, tmin), tmax)
    if t != T:
        code = SAT_THRUST
    # 2. roll and pitch together, 3. yaw
    a = _room(mixer, t, 0.0, M, 1, lo, hi)
    if a < 1.0 and code == SAT_NONE:
        code = SAT_ROLL_PITCH
    b = _room(mixer, t, a, M, 3, lo, hi)
    if b < 1.0 and code == SAT_NONE:
        code = SAT_YAW
    for i in range(mixer.shape[0]):
        f = (t * mixer[i, 0] + a * (mixer[i, 1] * M[0] + mixer[i, 2] * M[1])
             + b * mixer[i, 3] * M[2])
        out[i] = np.sqrt(max(f, 0.0) / k_eta)
    return code
