"""Assembly: a validated scenario turned into the compiled core's parameters and initial state.

:func:`build` gives a run's :class:`system.Params` (the core and one record per component the
scenario uses, ``None`` for the others) and its initial state, laid out by
:func:`state_layout` (state.py). Random sequences (turbulence, sensor noise) are drawn here,
seeded by ``simulation.seed``, one stream each.
"""

from __future__ import annotations

import numpy as np

from . import disturbances as dist
from . import sensing, signals, timelaws, waypoints
from .cable_statics import distribution
from .control.cable import CableLaw
from .control.force import Adaptive
from .control.manipulator import Manipulators
from .control.manipulator_dynamic import InnerLoop
from .control.payload_attitude import (FD_RATE_EXACT, FD_RATE_ZERO, MOMENT_CONSISTENT,
                                       MOMENT_PRINTED, AttitudeLaw, attachment_constants)
from .geometry import euler_to_R, quat_to_R
from .graph import laplacian, link_dropped
from .models import contact
from .models.arm_dynamics import ArmDynamics
from .models.cable import Cables
from .models.quadrotor import EulerAttitude, RotationAttitude
from .models.rigid_payload import RigidPayload
from .models.rotors import Rotors
from .params import AGENT_PARAMS, P_CB, P_CP, Core
from .schema import Scenario, cable_start
from .sensing import NM, NP, Sensed
from .state import Layout
from .system import ATTITUDE_LOOPS, Dynamic, Params

#: q-index of the third coordinate of the partial inverse (6.53).
ARM_COLUMNS = {"phi": 3, "eta1": 6, "eta2": 7, "joints": -1}   # joints: x_c, eta_1, eta_2


def state_layout(sc: Scenario) -> Layout:
    """Where each state of a run of ``sc`` is (state.Layout)."""
    dynamic = _dynamic_level(sc)
    agent = ("arm_dynamic" if dynamic else "arm") if sc.manipulator else \
        ATTITUDE_LOOPS[sc.attitude.loop][2]
    return Layout(sc.n, agent, sc.payload.kind, sc.control.law in ("adaptive", "consensus"),
                  bool(sc.sensing and sc.sensing.differentiator), reference=dynamic,
                  rotors=sc.agent.rotors is not None,
                  trim=sc.agent.rotors is not None and sc.agent.rotors.thrust_trim is not None)


def _dynamic_level(sc: Scenario) -> bool:
    return sc.manipulator is not None and sc.manipulator.level == "dynamic"


def build(sc: Scenario) -> tuple[Params, np.ndarray]:
    """Compiled parameters and initial state of a validated scenario."""
    p = params(sc)
    return p, initial_state(sc, p, state_layout(sc))


def structure(sc: Scenario) -> tuple:
    """What a scenario's run compiles for: the adaptive integrator or the fixed-step one, and
    the type of each compiled component (NoneType where it is pruned). Scenarios of one
    structure share their kernel."""
    return sc.simulation.method == "dopri5", tuple(type(c).__name__ for c in params(sc))


def one_of_each_structure(scenarios: dict[str, Scenario]) -> tuple[list[str], list[str]]:
    """The names of ``scenarios``: one of each structure, and the rest. Processes working
    through the first list side by side compile different kernels, and the rest then find
    theirs in the cache (two processes compiling the same kernel at once both pay for it)."""
    seen, first, rest = set(), [], []
    for name, sc in scenarios.items():
        key = structure(sc)
        (rest if key in seen else first).append(name)
        seen.add(key)
    return first, rest


def params(sc: Scenario) -> Params:
    """The compiled parameters of a validated scenario: its core and components."""
    layout = state_layout(sc)
    arms = sc.manipulator
    field, loop, model = ATTITUDE_LOOPS["ideal" if arms else sc.attitude.loop]
    components = {field: loop.of(sc.attitude)} if field else {}
    if model == "euler":
        components["euler"] = EulerAttitude(felt=int(any(sc.attitude.contact_offset)))
    elif model == "rotation":
        components["rotation"] = RotationAttitude(reproject=1)
    return Params(
        core=_core(sc, layout),
        adaptive=_adaptive(sc) if sc.control.law in ("adaptive", "consensus") else None,
        rigid=_rigid(sc) if sc.payload.kind == "rigid" else None,
        law=_attitude_law(sc) if sc.control.law == "attitude" else None,
        arms=Manipulators(arm=np.tile(arms.params(sc.simulation.gravity).to_array(), (sc.n, 1)),
                          gain=np.full(sc.n, arms.gain), column=ARM_COLUMNS[arms.redundancy],
                          threshold=arms.singular_threshold) if arms else None,
        hooks=_hooks(sc), cable=_cables(sc) if sc.cable else None,
        carry=_carry(sc) if sc.control.law == "cable" else None,
        dynamic=_dynamic(sc, layout) if _dynamic_level(sc) else None,
        rotors=_rotors(sc, layout) if sc.agent.rotors else None,
        sensed=Sensed(values=np.zeros(sc.n * NM + NP)) if sc.sensors else None, **components)


def _rotors(sc: Scenario, layout: Layout) -> Rotors:
    """The vehicle set's rotors (schema.Rotors), the rotor speeds after the agent's states."""
    r = sc.agent.rotors
    slices = layout.slices()
    return Rotors.of(r.vehicle_set(), r.aero, at=slices["rotor_speed"][1],
                     speeds_feedforward=r.feedforward == "speeds",
                     trim_at=slices["thrust_trim"][1] if r.thrust_trim is not None else -1,
                     trim_rate=r.thrust_trim or 0.0)


def _dynamic(sc: Scenario, layout: Layout) -> Dynamic:
    """The full dynamics' limits and inner loop (models/arm_dynamics.py,
    control/manipulator_dynamic.py); the controller's model has its link masses off by
    ``mass_error``."""
    d, arm = sc.manipulator.dynamic, sc.manipulator
    true = arm.params(sc.simulation.gravity)
    wrong = arm.model_copy(update={"link_masses": [m * (1.0 + d.mass_error)
                                                   for m in arm.link_masses]})
    model = wrong.params(sc.simulation.gravity) if d.mass_error else true
    lo, hi = zip(*d.joint_limits)
    return Dynamic(
        plant=ArmDynamics(rotor_max=float(d.rotor_thrust_limit), torque_max=float(d.torque_limit),
                          joint_lo=tuple(map(float, lo)), joint_hi=tuple(map(float, hi))),
        loop=InnerLoop(model=np.tile(model.to_array(), (sc.n, 1)),
                       gains=(float(d.bandwidth), float(d.attitude_bandwidth), float(d.damping),
                              float(d.yaw_bandwidth), float(d.max_tilt),
                              float(d.joint_bandwidth)),
                       contact_scale=1.0 + float(d.payload_error),
                       reference_at=layout.reference_at))


def _cables(sc: Scenario) -> Cables:
    c = sc.cable
    return Cables(k=float(c.stiffness), c=float(c.damping),
                  L=np.array([a.cable_length or c.length for a in sc.agents], dtype=float),
                  floor=int(c.floor), floor_k=float(c.floor_stiffness),
                  floor_c=float(c.floor_damping), floor_mu=float(c.floor_friction),
                  height=float(sc.payload.radius))


def _carry(sc: Scenario) -> CableLaw:
    g = sc.control.cable
    rigid = sc.payload.kind == "rigid"
    P_pinv, mu_s = distribution([a.attachment for a in sc.agents], rigid, g.spread,
                                sc.payload.mass * sc.simulation.gravity)
    return CableLaw(kx=float(g.k_x), kv=float(g.k_v), kR=float(g.k_R), kOm=float(g.k_Omega),
                    kp=float(g.k_p), kd=float(g.k_d), P_pinv=np.ascontiguousarray(P_pinv),
                    mu_s=np.ascontiguousarray(mu_s),
                    R_d=_rows(quat_to_R(sc.control.payload_attitude.target)))


def _core(sc: Scenario, layout: Layout) -> Core:
    n, att, est = sc.n, sc.attitude, sc.control.estimation
    tile = lambda v: np.tile(np.asarray(v, dtype=float), (n, 1))  # noqa: E731
    K_f = sc.control.K if sc.control.K is not None else np.zeros((3, 3))
    gain = [a.estimation_gain or est.gain for a in sc.agents]
    mu = [a.consensus_gain or est.consensus_gain or g for a, g in zip(sc.agents, gain)]
    columns = {
        "m": [a.mass or sc.agent.mass for a in sc.agents],
        "J": [a.inertia or sc.agent.inertia for a in sc.agents],
        "Gamma": [np.ravel(a.Gamma or sc.control.Gamma) for a in sc.agents],
        "r": [a.attachment for a in sc.agents],
        "contact_b": np.full(n, sc.contact.stiffness),
        "contact_p": np.full(n, float(contact.LAWS[sc.contact.law][1] or sc.contact.exponent)),
        "est_gain": gain, "psi_des": np.full(n, att.yaw),
        "cos_psi": np.full(n, np.cos(att.yaw)), "sin_psi": np.full(n, np.sin(att.yaw)),
        "K": tile(att.K), "Kp": tile(att.Kp), "Kd": tile(att.Kd),
        "K_f": [np.ravel(a.K if a.K is not None else K_f) for a in sc.agents],
        "rho": tile(att.contact_offset), "lift": sc.lifts(),
        # 1.0 exactly when the gains are equal: (4.16) as the thesis writes it, bit for bit
        "cons_ratio": [m / g for m, g in zip(mu, gain)]}
    agent = np.column_stack([np.reshape(np.asarray(columns[name], dtype=float), (n, size))
                             for name, size in AGENT_PARAMS])
    team = n * signals.NS_AGENT
    refs = reference_table([(team + signals.G_VD, sc.control.velocity),
                            (team + signals.G_SH, sc.control.setpoint_shape)]
                           + [(i * signals.NS_AGENT + signals.S_SQ, a.squeeze)
                              for i, a in enumerate(sc.agents)], _path_rows(sc))
    return Core(n=n, g=float(sc.simulation.gravity), M_c=float(sc.payload.mass),
                max_speed=float(sc.simulation.max_speed), na=layout.na, nu=layout.nu,
                nc=layout.nc, payload_at=layout.payload_at, control_at=layout.control_at,
                levant_at=layout.levant_at, contact_kind=contact.LAWS[sc.contact.law][0],
                agent=agent, refs=refs)


def reference_table(targets, rows=()) -> np.ndarray:
    """The reference table (timelaws.table) of ``[(offset, terms), ...]``, and of ``rows``,
    ``[(offset, table rows), ...]`` (a waypoint path's)."""
    return timelaws.table([(offset, [t.row() for t in terms]) for offset, terms in targets]
                          + list(rows))


def _path_rows(sc: Scenario) -> list:
    """The waypoint path's terms: its position into x^d, its velocity into v^d (whose
    ``control.velocity`` is then empty, schema.Control)."""
    w, team = sc.control.trajectory, sc.n * signals.NS_AGENT
    if w is None:
        return []
    velocity = waypoints.rows(w.times, w.points, w.order, 1, w.stops)
    return [(team + signals.G_VD, velocity),
            (team + signals.G_XD, waypoints.rows(w.times, w.points, w.order, 0, w.stops))]


def _laplacians(sc: Scenario) -> tuple[np.ndarray, list]:
    """The consensus Laplacian (4.21) (zeros without a graph) and [(time, Laplacian after)]
    for each link drop, in time order."""
    n = sc.n
    L = np.zeros((n, n))
    if sc.control.law == "consensus":
        L = laplacian(sc.control.estimation.graph, n)
    drops, lap = [], L
    for f in sorted((f for f in sc.faults if f.kind == "link_drop"), key=lambda f: f.time):
        lap = link_dropped(lap, *f.link)
        drops.append((f.time, lap))
    return L, drops


def _adaptive(sc: Scenario) -> Adaptive:
    """The estimation law with its Laplacians in compressed rows on the initial graph's
    pattern (link drops only remove edges)."""
    L, drops = _laplacians(sc)
    rows, cols = np.nonzero(L)
    indptr = np.searchsorted(rows, np.arange(sc.n + 1)).astype(np.int64)
    weights = np.array([L[rows, cols]] + [D[rows, cols] for _, D in drops], dtype=float)
    return Adaptive(sign=-1.0 if sc.control.estimation.sign == "proof" else 1.0, indptr=indptr,
                    indices=cols.astype(np.int64), weights=weights.reshape(len(drops) + 1, -1),
                    drops=np.array([t for t, _ in drops], dtype=float))


def _rows(M) -> tuple:
    return tuple(tuple(float(x) for x in row) for row in np.asarray(M, dtype=float))


def _rigid(sc: Scenario) -> RigidPayload:
    I_c = np.array(sc.payload.inertia, dtype=float)
    return RigidPayload(I_c=_rows(I_c), I_c_inv=_rows(np.linalg.inv(I_c)))


def _attitude_law(sc: Scenario) -> AttitudeLaw:
    pa = sc.control.payload_attitude
    r_bar, G0_inv = attachment_constants(np.array([a.attachment for a in sc.agents], float))
    q_d = pa.target
    return AttitudeLaw(q_d=tuple(float(x) for x in q_d), R_d=_rows(quat_to_R(q_d)),
                       r_bar=r_bar, G0_inv=G0_inv,
                       k_q=float(pa.k_q), k_Omega=float(pa.k_Omega),
                       fd_rate=FD_RATE_EXACT if pa.fd_rate == "exact" else FD_RATE_ZERO,
                       moment=MOMENT_PRINTED if pa.moment == "printed" else MOMENT_CONSISTENT)


def _hooks(sc: Scenario):
    """The disturbances record (disturbances.pack) of the wind, sensing, limits and faults
    blocks, or None without any; random sequences seeded by simulation.seed, one stream
    each. Link drops belong to the estimation law (:func:`_adaptive`)."""
    w, se, lim = sc.wind, sc.sensing, sc.limits
    if w is None and se is None and lim is None and all(f.kind == "link_drop"
                                                        for f in sc.faults):
        return None
    n, sim = sc.n, sc.simulation
    parts = {}
    rows = np.tile(dist.NO_FAULT, (n + 1, 1))
    if w is not None:   # with the rotors' aerodynamics, theirs is the agents' drag
        aero = sc.agent.rotors is not None and sc.agent.rotors.aero
        rows[:, dist.A_DRAG] = [0.0 if aero else w.drag] * n + [w.payload_drag]
        parts["wind_mean"] = w.mean
        if w.gust is not None:
            parts["gust"] = [w.gust.start, w.gust.duration, *w.gust.amplitude]
        if w.turbulence is not None:
            tu = w.turbulence
            dt = 1.0 / tu.rate
            parts.update(turb_dt=dt, turb=dist.dryden_samples(
                tu.intensity, tu.scale, tu.airspeed, dt, int(np.floor(sim.t_final / dt)) + 2,
                np.random.default_rng([sim.seed, 1])))
    if se is not None:
        dt = 1.0 / se.rate
        parts.update(sense_on=1, noise_dt=dt, noise=sensing.noise_samples(
            se.velocity_noise, se.force_noise, n, sim.t_final, dt,
            np.random.default_rng([sim.seed, 2])))
        if se.differentiator is not None:
            parts.update(levant_L=se.differentiator.lipschitz, f_rate_mode=(
                sensing.FRATE_LEVANT if se.differentiator.use == "levant"
                else sensing.FRATE_EXACT))
    if lim is not None:
        parts["limits"] = [lim.max_thrust or np.inf,
                           np.tan(lim.max_tilt) if lim.max_tilt else np.inf]
    for f in sc.faults:
        if f.kind == "thrust_loss":
            rows[f.agent - 1, [dist.A_LOSS_TIME, dist.A_LOSS]] = f.time, f.fraction
        elif f.kind == "detach":
            rows[f.agent - 1, dist.A_DETACH] = f.time
    return dist.pack(n, rows=rows, **parts)


def initial_state(sc: Scenario, p: Params, layout: Layout) -> np.ndarray:
    """The state at t = 0: agents undeformed at their attachment points x_i(0) = a_i(0) (or
    preloaded), moving with the payload, at their initial attitude (or the desired one); the
    estimates and the differentiator at their starting values."""
    y0 = np.zeros(layout.size)
    put = lambda name, value, i=None: y0.__setitem__(layout.index(name, i), value)  # noqa: E731
    x_c = np.array(sc.payload.position, dtype=float)
    put("x_c", x_c)
    put("v_c", sc.payload.velocity)
    R_c = np.eye(3)
    if sc.payload.kind == "rigid":
        put("q_c", sc.payload.attitude)
        put("Omega_c", sc.payload.angular_velocity)
        R_c = quat_to_R(np.array(sc.payload.attitude))
    for i, a in enumerate(sc.agents):
        if p.adaptive is not None:
            put("M_hat", a.mass_estimate, i)
        if sc.manipulator is not None:
            put("q", sc.manipulator.q0(a), i)
            if p.dynamic is not None:   # at rest, the reference at q_i(0)
                put("q_ref", sc.manipulator.q0(a), i)
            continue
        if sc.cable is not None:
            put("x", cable_start(sc, i), i)
        else:
            put("x", x_c + R_c @ np.array(a.attachment), i)   # a_i = x_c + R_c r_i (5.5)
        put("v", sc.payload.velocity, i)
        if p.euler is not None:
            put("Phi", a.euler, i)
        elif p.rotation is not None:   # R row by row, then Omega = 0
            put("R", euler_to_R(np.array(a.euler)).ravel(), i)
    if sc.payload.preload:
        _preload(sc, p, y0, layout)
    if layout.levant_at >= 0:
        _start_differentiator(sc, p, y0, layout)
    if starts_at_desired(sc):
        _start_at_desired_attitude(sc, p, y0, layout)
    if p.rotors is not None:
        _start_rotors(sc, p, y0, layout)
    return y0


def starts_at_desired(sc: Scenario) -> bool:
    """Whether the quadcopters start at their desired attitude: ``attitude.start_at_desired``,
    or, unset, for the rigid-payload law (Ch. 5) only. Started level, 5.5.3-a's PD transient
    tips the payload over (|q_v^e| = 0.98 at 4.8 s) and two of its claims fail
    (docs/payload-attitude.md); the Ch. 3-4 scenarios start level, at ``agents[].euler``."""
    if sc.attitude.start_at_desired is None:
        return sc.control.law == "attitude"
    return sc.attitude.start_at_desired


def _signal_row(sc: Scenario, p: Params, y0: np.ndarray) -> np.ndarray:
    """The closed loop's signals at (0, y0), by the kernel the run will use (Dormand-Prince's
    for its runs; with sensors, the sensed one), so that placing the team compiles no other.
    The team is placed from the truth: with sensors, their readings are made exact first
    (an ideal sensor gives the unsensed loop's bits, tests/test_sensors_loop.py)."""
    from .integrate import evaluate  # noqa: PLC0415 (the compiled core, only when needed)

    dopri5 = sc.simulation.method == "dopri5"
    if p.sensed is not None:
        from .sensor_loop import Suite  # noqa: PLC0415

        ideal = sc.sensors.model_copy(update={"imu": None, "mocap": None, "force": None,
                                              "payload": None})
        plant = evaluate(0.0, y0, p, dopri5=dopri5)[1]   # its contact forces, for the readings
        Suite(sc.model_copy(update={"sensors": ideal}), p, y0).sample(0.0, y0, plant)
    return evaluate(0.0, y0, p, dopri5=dopri5)[1]


def _agent_signal(S, i, name):
    o = i * signals.NS_AGENT + signals.AGENT_OFFSET[name]
    return S[o:o + signals.info(name).size]


def _preload(sc: Scenario, p: Params, y0: np.ndarray, layout: Layout) -> None:
    """Move each agent to where its contact force equals its setpoint f_i^d(0): x_i = a_i + z_i^d,
    evaluated by the compiled closed loop itself."""
    S = _signal_row(sc, p, y0)
    A = p.core.agent
    for i in range(p.n):
        f_d = np.asarray(_agent_signal(S, i, "f_d"))
        if p.cable is not None:   # d_i^d = (L_i + |f_i^d| / k_c) f_i^d / |f_i^d|
            T = np.linalg.norm(f_d)
            z_d = (p.cable.L[i] + T / p.cable.k) * f_d / T
        else:
            z_d = contact.deformation(p.core.contact_kind, A[i, P_CB], A[i, P_CP], f_d)
        y0[layout.index("x", i)] += np.array(z_d) - _agent_signal(S, i, "z")


def _start_differentiator(sc: Scenario, p: Params, y0: np.ndarray, layout: Layout) -> None:
    """Start Levant's differentiator at the first force measurement, z0 = f_i(0) measured,
    with z1 = 0: from z0 = 0 it first has to slew across the newtons of the preload, which
    doubles its start-up error in f_i' (robustness/attitude-levant: 38 against 17-18 N/s,
    tools/attitude_levant_figure.py --rates)."""
    S = _signal_row(sc, p, y0)
    for i in range(p.n):
        y0[layout.index("z0", i)] = _agent_signal(S, i, "f_meas")


def _start_rotors(sc: Scenario, p: Params, y0: np.ndarray, layout: Layout) -> None:
    """Start each agent's rotors at the speeds the mixer commands at t = 0, the motors' own
    steady state: the rotors then give the initial thrust and moment (below saturation), as
    the agents without rotors do."""
    S = _signal_row(sc, p, y0)
    for i in range(p.n):
        y0[layout.index("rotor_speed", i)] = _agent_signal(S, i, "rotor_cmd")


def _start_at_desired_attitude(sc: Scenario, p: Params, y0: np.ndarray, layout: Layout) -> None:
    """Set each quadcopter's attitude to the one its force law asks for at t = 0, at rest."""
    S = _signal_row(sc, p, y0)
    for i in range(p.n):
        if p.euler is not None:
            y0[layout.index("Phi", i)] = _agent_signal(S, i, "euler_des")
        elif p.rotation is not None:
            y0[layout.index("R", i)] = _agent_signal(S, i, "R_des")
