"""The scenario schema (pydantic): every parameter of a run, its default and its rules.

A scenario file states every parameter it changes from the defaults; the defaults live here,
once. Every rejection names the field and the rule (:class:`ScenarioError`), so bad input never
reaches the compiled core. This package validates only: loading files is loading.py, turning a
valid scenario into the compiled core's parameters is assembly.py, and nothing here imports
or compiles the compiled core (the start checks of cables and dynamic manipulators evaluate
their statics in plain numpy: cable_statics.py, models/arm_statics.py).

The sections of a file are modules: ``run`` ([simulation], [[claims]]), ``team`` ([payload],
[contact], [attitude], [agent], [[agents]]), ``control``, ``manipulator``, ``disturbances``
([wind], [sensing], [limits], [[faults]]), ``sensors`` and ``cable``, on the shared pieces of
``base``; here the whole :class:`Scenario` and the rules that join its sections.
"""

from __future__ import annotations

from typing import Annotated, Optional

import numpy as np
from pydantic import Field, model_validator

from .. import timelaws
from .base import (
    EXCLUDES,
    ScenarioError,
    ScenarioWarning,
    Term,
    _Model,
    check_attachments,
)
from .cable import Cable
from .control import Control, Graph, PayloadAttitude
from .disturbances import MAX_SAMPLES, Fault, Limits, Sensing, Wind
from .manipulator import Manipulator
from .run import Claim, Simulation
from .sensors import Sensors
from .team import Agent, AgentDefaults, Attitude, Contact, Payload, Rotors

__all__ = ["Agent", "AgentDefaults", "Attitude", "Cable", "Claim", "Contact", "Control", "EXCLUDES",
           "Fault", "Graph", "Limits", "Manipulator", "Payload", "PayloadAttitude", "Rotors",
           "Scenario", "ScenarioError", "ScenarioWarning", "Sensing", "Sensors", "Simulation",
           "Term", "Wind", "cable_findings", "cable_start", "check_attachments", "warnings_of"]


class Scenario(_Model):
    name: str = "unnamed"
    title: str = ""
    description: str = ""
    thesis: Optional[str] = None
    figures: list[str] = []
    simulation: Simulation = Simulation()
    payload: Payload = Payload()
    contact: Contact = Contact()
    control: Control = Control()
    attitude: Attitude = Attitude()
    agent: AgentDefaults = AgentDefaults()
    manipulator: Optional[Manipulator] = None
    agents: Annotated[list[Agent], Field(min_length=1)]
    claims: list[Claim] = []
    # beyond the thesis (disturbances.py, sensing.py)
    wind: Optional[Wind] = None
    sensing: Optional[Sensing] = None
    sensors: Optional[Sensors] = None   # the controllers see sensor outputs (sensor_loop.py)
    limits: Optional[Limits] = None
    faults: list[Fault] = []
    cable: Optional[Cable] = None   # cables in place of the contact law (models/cable.py)

    @model_validator(mode="after")
    def _cables(self):
        """What cables allow: the point-mass laws or the cable controller, the ideal attitude
        for the latter, no aerial manipulators; per-agent cable fields only with [cable]."""
        law = self.control.law
        for i, a in enumerate(self.agents):
            for k in ("cable_length", "position"):
                if self.cable is None and getattr(a, k) is not None:
                    raise ValueError(f"agents.{i}.{k}: only with cables (add [cable])")
        if self.cable is None:
            if law == "cable":
                raise ValueError("control.law: 'cable' drives cables: add [cable]")
            return self
        if self.manipulator is not None:
            raise ValueError("cable: aerial manipulators ([manipulator]) touch the payload; "
                             "cables are for quadrotors")
        if law == "attitude":
            raise ValueError("control.law: 'attitude' (5.19) needs the force rate of a "
                             "contact spring; with [cable] use 'cable' (or, for a point "
                             "mass, 'known', 'adaptive', 'consensus')")
        if law == "cable" and self.attitude.loop != "ideal":
            raise ValueError("attitude.loop: law = 'cable' runs with the 'ideal' attitude "
                             "(its command has no exact rate for the 'pd' or 'geometric' loop)")
        if self.payload.kind == "rigid" and law != "cable":
            raise ValueError("control.law: a rigid payload on cables is carried with 'cable'")
        if law == "cable":
            self._check_cable_tensions()
        return self

    def _check_cable_tensions(self):
        """The cable controller's hover forces (cable_statics.hover_forces) must pull every
        cable: a payload whose attachment points cannot balance its weight's moment with
        pulling cables (the centre of mass outside them, seen from above), or collinear ones,
        is refused."""
        from ..cable_statics import hover_forces  # noqa: PLC0415

        r = np.array([a.attachment for a in self.agents], dtype=float)
        rigid = self.payload.kind == "rigid"
        R_d = np.eye(3)
        if rigid:
            try:
                check_attachments(r)
            except ValueError as e:
                raise ValueError(f"agents.attachment: {e}") from None
            R_d = _rotation(self.control.payload_attitude.target)
        weight = self.payload.mass * self.simulation.gravity
        f = hover_forces(r, rigid, self.control.cable.spread, weight, R_d)
        low = int(np.argmin(f[:, 2]))
        if not f[low, 2] > 1e-6 * weight:
            raise ValueError(
                f"agents.attachment: at hover the cable controller would ask cable {low + 1} "
                f"for a vertical force {f[low, 2]:.3g} N <= 0: cables only pull, and these "
                "attachment points cannot balance the weight's moment (put the centre of mass "
                "inside them, seen from above)")

    @model_validator(mode="after")
    def _robustness(self):
        """Cross-field rules of the wind, sensing, limits and faults blocks."""
        if self.manipulator is not None:
            self._check_manipulator_robustness()
            if self.manipulator.level == "dynamic":
                self._check_dynamic_level()
        geometric = self.attitude.loop == "geometric"
        if geometric and self.limits is not None and self.limits.max_tilt is not None:
            raise ValueError("limits.max_tilt: needs attitude.loop = 'pd' or 'ideal' (the "
                             "geometric law's desired attitude follows F (2.32): limiting its "
                             "tilt needs F'' of the limited command); max_thrust is accepted")
        d = self.sensing.differentiator if self.sensing else None
        if d is not None and d.use == "levant" and not (geometric or
                                                        self.control.law == "attitude"):
            raise ValueError("sensing.differentiator.use: 'levant' feeds the geometric law's "
                             "jerk or the f_i' of (5.19); needs attitude.loop = 'geometric' "
                             "or control.law = 'attitude'")
        T, n = self.simulation.t_final, len(self.agents)
        rates = [("wind.turbulence.rate", 3, self.wind.turbulence.rate if self.wind
                  and self.wind.turbulence else 0.0),
                 ("sensing.rate", 6 * n, self.sensing.rate if self.sensing else 0.0)]
        for where, channels, rate in rates:   # seeded sequences are drawn in advance
            if T * rate * channels > MAX_SAMPLES:
                raise ValueError(f"{where}: t_final * rate = {T * rate:.3g} samples of "
                                 f"{channels} signals exceed {MAX_SAMPLES:.0e} values")
        seen = set()
        for k, f in enumerate(self.faults):
            where = f"faults.{k}"
            if f.agent is not None and f.agent > n:
                raise ValueError(f"{where}.agent: {f.agent} is not in 1..{n}")
            if f.kind == "link_drop":
                i, j = f.link
                if self.control.law != "consensus":
                    raise ValueError(f"{where}.kind: link_drop needs control.law = 'consensus'")
                if max(i, j) > n or i == j:
                    raise ValueError(f"{where}.link: must be two different agents in 1..{n}")
                from ..graph import laplacian, link_dropped  # noqa: PLC0415
                try:
                    link_dropped(laplacian(self.control.estimation.graph, n), i, j)
                except ValueError as e:
                    raise ValueError(f"{where}.link: {e}") from None
            key = (f.kind, f.agent or tuple(sorted(f.link)))
            if key in seen:
                raise ValueError(f"{where}: a second {f.kind} fault of the same agent or link")
            seen.add(key)
        return self

    def _check_dynamic_level(self):
        """Joint limits that hold q_i(0), and actuators that can hold the team at hover: the
        joint torques of G(q) + J_a^T f (6.41) at q_i(0) with the base level and f the
        payload's weight share, and the rotors' total against the weight."""
        from ..models import arm_statics  # noqa: PLC0415 (only for this check)

        d, arm, g = self.manipulator.dynamic, self.manipulator, self.simulation.gravity
        params = arm.params(g)
        share = self.payload.mass * g / len(self.agents)
        need = arm_statics.weight(params) + share
        if 4 * d.rotor_thrust_limit < need:
            raise ValueError(f"manipulator.dynamic.rotor_thrust_limit: 4 x "
                             f"{d.rotor_thrust_limit:g} N is below the {need:.4g} N hover needs "
                             "(arm and payload share)")
        for i, a in enumerate(self.agents):
            if a.q0 is None:   # refused below, by the check that names it
                continue
            q = arm.q0(a)
            for j, (lo, hi) in enumerate(d.joint_limits):
                if not lo <= q[6 + j] <= hi:
                    raise ValueError(f"agents.{i}.q0: eta_{j + 1} = {q[6 + j]:.4g} rad is "
                                     f"outside manipulator.dynamic.joint_limits [{lo:.4g}, "
                                     f"{hi:.4g}]")
            level = q.copy()
            level[3:5] = 0.0
            tau = arm_statics.hover_joint_torques(level, params, share)
            j = int(np.argmax(np.abs(tau)))
            if abs(tau[j]) > d.torque_limit:
                raise ValueError(f"manipulator.dynamic.torque_limit: {d.torque_limit:.4g} N m is "
                                 f"below the {abs(tau[j]):.4g} N m joint {j + 1} of agent "
                                 f"{i + 1} needs at hover")

    def _check_manipulator_robustness(self):
        """What the kinematic-level aerial manipulators (6.52) refuse: the law sets end-effector
        velocities, so no thrust, tilt, velocity sensor, force rate or drag on the arms exists."""
        why = "aerial manipulators ([manipulator]) are driven at the kinematic level (6.52)"
        if self.limits is not None:
            raise ValueError(f"limits: {why}: no thrust or tilt is modelled; remove [limits]")
        if self.wind is not None and "drag" in self.wind.model_fields_set and self.wind.drag:
            raise ValueError(f"wind.drag: {why}: drag on the arms has no force balance to "
                             "enter; only wind.payload_drag acts (on the payload)")
        if self.sensing is not None and self.sensing.velocity_noise:
            raise ValueError(f"sensing.velocity_noise: {why}: the law measures no velocity "
                             "(x_i' is its own command); use force_noise")
        if self.sensing is not None and self.sensing.differentiator is not None:
            raise ValueError(f"sensing.differentiator: {why}: the law uses no force rate f_i'")
        for k, f in enumerate(self.faults):
            if f.kind == "thrust_loss":
                raise ValueError(f"faults.{k}.kind: thrust_loss: {why}: no thrust is modelled")

    @model_validator(mode="after")
    def _rotors(self):
        """Rotors under the loops that command a moment (pd: its torque (2.16) is the body
        moment, geometric: (2.28)), strong enough to hover each agent with its share."""
        if self.agent.rotors is None:
            return self
        if self.manipulator is not None:
            raise ValueError("agent.rotors: aerial manipulators ([manipulator]) have their own "
                             "rotor model; remove [agent.rotors]")
        if self.attitude.loop == "ideal":
            raise ValueError("agent.rotors: attitude.loop = 'ideal' commands no moments to mix; "
                             "use 'pd' or 'geometric'")
        w = self.wind
        if self.agent.rotors.aero and w is not None and "drag" in w.model_fields_set and w.drag:
            raise ValueError("wind.drag: with agent.rotors.aero the rotor and frame drag are "
                             "the agents' drag (in the wind); remove wind.drag")
        v, g = self.agent.rotors.vehicle_set(), self.simulation.gravity
        most = v.n_rotors * v.k_eta * v.omega_max ** 2
        for i, a in enumerate(self.agents):
            need = ((a.mass or self.agent.mass) + self.payload.mass / len(self.agents)) * g
            if most <= need:
                raise ValueError(f"agent.rotors.omega_max: {v.n_rotors} rotors at "
                                 f"{v.omega_max:g} rad/s give {most:.4g} N, not above the "
                                 f"{need:.4g} N agent {i + 1} and its payload share weigh")
        return self

    @model_validator(mode="after")
    def _control_rate(self):
        """A sampled controller's period is a whole number of steps, and the output times are
        samples (so that the logged controller signals are those held)."""
        if self.control.rate is None:
            return self
        sim = self.simulation
        if sim.method == "dopri5":
            raise ValueError("control.rate: a sampled controller needs a fixed step "
                             "(simulation.method rk4 or rk8), not dopri5")
        period = 1.0 / self.control.rate
        for what, ratio in (("1 / control.rate must be a whole multiple of simulation.dt",
                             period / sim.dt),
                            ("simulation.output_dt must be a whole multiple of 1 / control.rate",
                             sim.output_dt / period)):
            if not (ratio >= 1.0 - 1e-9 and abs(ratio - round(ratio)) <= 1e-9 * ratio):
                raise ValueError(f"control.rate: {what} ({ratio:.6g})")
        return self

    @model_validator(mode="after")
    def _sensors(self):
        """Sensors feed a sampled controller: each is sampled at the controller's samples, so
        its rate divides control.rate, which is at most the plant's step rate."""
        if self.sensors is None:
            return self
        if self.control.rate is None:
            raise ValueError("sensors: the controllers read the sensors at their samples; set "
                             "control.rate (Hz)")
        why = {"sensing": "[sensing]'s noise is the other measurement model; give one of them",
               "cable": "the cable controller reads the payload's state, which no sensor here "
                        "measures",
               "manipulator": "aerial manipulators' laws read no velocity or attitude"}
        for what, off in (("sensing", self.sensing is not None),
                          ("cable", self.control.law == "cable"),
                          ("manipulator", self.manipulator is not None)):
            if off:
                raise ValueError(f"sensors: not with {what}: {why[what]}")
        if self.sensors.imu is not None and self.attitude.loop == "ideal":
            raise ValueError("sensors.imu: attitude.loop = 'ideal' has no attitude loop to read "
                             "the gyroscope")
        if self.sensors.payload is not None and self.control.law != "attitude":
            raise ValueError("sensors.payload: only the Ch. 5 law (control.law = 'attitude') "
                             "reads the payload's state")
        step, control = 1.0 / self.simulation.dt, self.control.rate
        for name in ("imu", "mocap", "force", "payload"):
            sensor = getattr(self.sensors, name)
            if sensor is None:
                continue
            where, rate = f"sensors.{name}.rate", sensor.rate
            if rate > step * (1.0 + 1e-9):
                raise ValueError(f"{where}: {rate:g} Hz is above the plant's step rate {step:g} Hz "
                                 "(1 / simulation.dt)")
            ratio = control / rate
            if not (ratio >= 1.0 - 1e-9 and abs(ratio - round(ratio)) <= 1e-9 * ratio):
                raise ValueError(f"{where}: {rate:g} Hz must be control.rate = {control:g} Hz "
                                 "divided by a whole number (the sensors are sampled at the "
                                 "controller's samples)")
        return self

    @model_validator(mode="after")
    def _consistent(self):
        n = len(self.agents)
        rigid = self.payload.kind == "rigid"
        if rigid and self.manipulator is not None:
            raise ValueError("payload.kind: aerial manipulators ([manipulator], Ch. 6) carry a "
                             "point-mass payload, not 'rigid'")
        if rigid and self.cable is None:
            self._check_rigid()
        elif self.control.law == "attitude":
            raise ValueError("control.law: 'attitude' (5.19) needs payload.kind = 'rigid'")
        shape = self.control.setpoint_shape
        if any(t.value[1] or t.value[2] for t in shape):
            raise ValueError("control.setpoint_shape: the shape s(t) of f_i^d is the first "
                             "component; the others are unused and must be 0")
        if rigid and [t.row() for t in shape] != [Term(value=[1.0, 0.0, 0.0]).row()]:
            raise ValueError("control.setpoint_shape: law = 'attitude' sets f^d by (5.21); "
                             "the shape applies to the point-mass laws only")
        self._check_agent_gains()
        findings = self.setpoint_findings()
        if findings and not self.control.allow_unbalanced_setpoints:
            raise ValueError(f"{findings[0]} (control.allow_unbalanced_setpoints = true runs "
                             "it anyway, to study what happens)")
        if self.control.estimation.graph is not None:
            from ..graph import laplacian  # noqa: PLC0415 (graph imports this module's types)
            try:
                laplacian(self.control.estimation.graph, n)
            except ValueError as e:
                raise ValueError(f"control.estimation.{e}") from None
        for i, a in enumerate(self.agents):
            if self.manipulator is not None and a.q0 is None:
                raise ValueError(f"agents.{i}.q0: required for aerial manipulators "
                                 "([manipulator] is set): 8 initial coordinates")
            if self.manipulator is None and a.q0 is not None:
                raise ValueError(f"agents.{i}.q0: only for aerial manipulators (add [manipulator])")
            if a.q0 is not None and abs(np.cos(self.manipulator.q0(a)[4])) < 1e-3:
                raise ValueError(f"agents.{i}.q0: pitch theta at gimbal lock (|cos theta| < 1e-3)")
        for c in self.claims:
            if isinstance(c.agent, int) and c.agent > n:
                raise ValueError(f"claims: agent {c.agent} of claim '{c.name}' is not in 1..{n}")
        return self

    def _check_agent_gains(self):
        """Per-agent gains and lifts only where the law has them; lifts for all or none."""
        uses = {"K": self.control.law == "attitude",
                "estimation_gain": self.control.law in ("adaptive", "consensus"),
                "consensus_gain": self.control.law == "consensus",
                "lift": self.control.law == "known"}
        for i, a in enumerate(self.agents):
            for name, used in uses.items():
                if getattr(a, name) is not None and not used:
                    raise ValueError(f"agents.{i}.{name}: not a gain of control.law = "
                                     f"'{self.control.law}'")
        if self.control.estimation.consensus_gain is not None and self.control.law != "consensus":
            raise ValueError("control.estimation.consensus_gain: only for control.law = "
                             "'consensus' (4.16)")
        given = [a.lift is not None for a in self.agents]
        if any(given) and not all(given):
            raise ValueError(f"agents.{given.index(False)}.lift: give every agent's lift or "
                             "none (none: the equal share M_c g / N)")

    def lifts(self) -> np.ndarray:
        """Each agent's lift f_z^d / s(t) of the known-mass law (N): as given, or the equal
        share M_c g / N (3.2)."""
        if self.agents[0].lift is not None:
            return np.array([a.lift for a in self.agents], dtype=float)
        return np.full(len(self.agents), self.payload.mass / len(self.agents)
                       * self.simulation.gravity)

    def setpoint_findings(self) -> list[str]:
        """The force setpoints' contradictions of what the law assumes, one line each: the
        point-mass laws' f_i^d = s(t) M_c g / N e3 + squeeze (3.2)-(3.3), (4.3) with squeezes
        that cancel and no z squeeze, carried weight s -> 1 (known mass) or s -> s_inf > 0
        (estimated mass); a rigid payload's squeezes with no net force or moment (5.21).
        Without a contact law nothing is carried and nothing is checked."""
        if self.contact.law == "none":
            return []
        grid = np.linspace(0.0, self.simulation.t_final, 257)
        s = np.stack([timelaws.values([t.row() for t in a.squeeze], grid) for a in self.agents],
                     axis=1)                                                   # (K, N, 3)
        out = []
        if self.payload.kind == "rigid":   # payload frame; with no net force the moment
            r = np.array([a.attachment for a in self.agents])   # is the same about any point
            F = np.abs(s.sum(axis=1)).max()
            tau = np.abs(np.cross(r, s).sum(axis=1)).max()
            if max(F, tau) > 1e-9 * max(1.0, np.abs(s).max()):
                out.append(f"agents.squeeze: squeeze forces on a rigid payload must be internal "
                           f"(no net force or moment, Lambda s = 0 (5.21)); found a net force "
                           f"up to {F:.3g} N and moment up to {tau:.3g} N m, which the law "
                           "would project away")
            return out
        total = np.abs(s.sum(axis=1)).max(axis=0)
        if total[:2].max() > 1e-9:
            out.append("agents.squeeze: x and y components must sum to zero over the agents "
                       f"at all times (3.3), largest sum {total[:2].max():.3g} N")
        z = np.abs(s[:, :, 2]).max()
        if z > 0:
            lift = ("s(t) M_c g / N (3.2), or s(t) agents[].lift" if self.control.law == "known"
                    else "s(t) M_hat_i g (4.3)")
            out.append("agents.squeeze: the z components must be 0: the force law gives each "
                       f"agent its lift f_z^d = {lift}; found {z:.3g} N")
        s_inf = timelaws.final_value([t.row() for t in self.control.setpoint_shape])[0]
        found = ("it oscillates or grows without end" if np.isnan(s_inf) else
                 f"it settles at {s_inf:.6g}")
        if self.control.law == "known" and not abs(s_inf - 1.0) <= 1e-9:
            out.append("control.setpoint_shape: the known-mass law needs sum_i f_z^d = M_c g "
                       f"(3.2), a shape s(t) that settles at 1; {found}")
        weight = self.payload.mass * self.simulation.gravity
        if self.control.law == "known" and not abs(self.lifts().sum() - weight) <= 1e-9 * weight:
            out.append(f"agents.lift: the lifts must sum to M_c g = {weight:.6g} N (3.2); they "
                       f"sum to {self.lifts().sum():.6g} N")
        if self.control.law != "known" and not s_inf > 0:
            out.append("control.setpoint_shape: with an estimated mass f_z^d = s(t) M_hat_i g "
                       "(4.3) carries the payload only if s(t) settles at a positive value; "
                       f"{found}")
        return out

    def _check_rigid(self):
        """Rigid payload (Ch. 5): law, loop, attachments (rank of Lambda (5.20)), squeeze."""
        if self.control.law != "attitude":
            raise ValueError("control.law: a rigid payload is carried with law = 'attitude' "
                             "(5.15)-(5.21)")
        if self.attitude.loop == "geometric":
            raise ValueError("attitude.loop: law = 'attitude' runs with the 'pd' loop "
                             "(Table 5.1) or 'ideal'")
        if self.attitude.loop != "pd" and any(self.attitude.contact_offset):
            raise ValueError("attitude.contact_offset: the contact torque (5.14) is modelled "
                             "with the 'pd' loop only")
        r = np.array([a.attachment for a in self.agents], dtype=float)
        try:
            check_attachments(r)
        except ValueError as e:
            raise ValueError(f"agents.attachment: {e}") from None
        # Squeeze inputs are projected on the null space of Lambda (5.21) by the closed form
        # the core uses (payload_attitude.wrench_split: centroid r_bar, G = sum |d|^2 I - d d^T);
        # check Lambda f_N = 0 where they are largest: a near-collinear layout leaves a residual.
        grid = np.linspace(0.0, self.simulation.t_final, 65)
        s = np.stack([timelaws.values([t.row() for t in a.squeeze], grid) for a in self.agents],
                     axis=1)                                        # (K, N, 3), payload frame
        d = r - r.mean(axis=0)
        G = (d * d).sum() * np.eye(3) - d.T @ d
        F, tau = s.sum(axis=1), np.cross(r, s).sum(axis=1)
        omega = np.linalg.solve(G, (tau - np.cross(r.mean(axis=0), F)).T).T
        f_N = s - F[:, None, :] / len(r) - np.cross(omega[:, None, :], d)
        res = np.maximum(np.abs(f_N.sum(axis=1)).max(axis=1),
                         np.abs(np.cross(r, f_N).sum(axis=1)).max(axis=1))
        worst = (res / np.maximum(1.0, np.abs(s).max(axis=(1, 2)))).max()
        if worst > 1e-9:
            raise ValueError(f"agents.squeeze: the null-space projection leaves Lambda f_N = "
                             f"{worst:.3g} (relative): the attachments are nearly collinear")

    @property
    def n(self) -> int:
        return len(self.agents)


def warnings_of(sc: Scenario) -> list[str]:
    """Warnings about a valid scenario: setpoints let through by allow_unbalanced_setpoints,
    a link drop that disconnects the consensus graph."""
    from ..graph import is_connected, laplacian, link_dropped  # noqa: PLC0415

    out = sc.setpoint_findings() if sc.control.allow_unbalanced_setpoints else []
    out += cable_findings(sc)
    if sc.control.law != "consensus":
        return out
    L = laplacian(sc.control.estimation.graph, sc.n)
    for f in sorted((f for f in sc.faults if f.kind == "link_drop"), key=lambda f: f.time):
        L = link_dropped(L, *f.link)
        if not is_connected(L):
            out.append(f"faults: after link {f.link[0]}-{f.link[1]} drops at t = {f.time:g} s "
                       "the consensus graph is disconnected: the estimates of each part "
                       "converge separately and their sum is no longer guaranteed (4.2.1)")
    return out


def _rotation(q) -> np.ndarray:
    """R of a unit quaternion [q0, qv] (5.1), by scipy (geometry.py's is compiled)."""
    from scipy.spatial.transform import Rotation  # noqa: PLC0415 (the schema loads fast)
    return Rotation.from_quat(np.roll(np.asarray(q, dtype=float), -1)).as_matrix()


def cable_start(sc: Scenario, i: int) -> np.ndarray:
    """Where agent i starts with cables: ``agents[i].position``, or its rest length L_i
    straight above its attachment point a_i = x_c + R_c r_i."""
    a = sc.agents[i]
    if a.position is not None:
        return np.array(a.position, dtype=float)
    R_c = _rotation(sc.payload.attitude) if sc.payload.kind == "rigid" else np.eye(3)
    L = a.cable_length or sc.cable.length
    return np.array(sc.payload.position) + R_c @ np.array(a.attachment) + [0.0, 0.0, L]


def cable_findings(sc: Scenario) -> list[str]:
    """Cables that start stretched (an agent farther from its attachment point than the rest
    length): valid, reported, so that the jerk of the first instant is no surprise."""
    if sc.cable is None:
        return []
    R_c = _rotation(sc.payload.attitude) if sc.payload.kind == "rigid" else np.eye(3)
    out = []
    for i, a in enumerate(sc.agents):
        L = a.cable_length or sc.cable.length
        d = np.linalg.norm(cable_start(sc, i) - np.array(sc.payload.position)
                           - R_c @ np.array(a.attachment))
        if d > L * (1 + 1e-12):
            out.append(f"agents.{i}.position: cable {i + 1} starts taut, stretched by "
                       f"{d - L:.3g} m (|d| = {d:.6g} m > L = {L:g} m): its tension starts at "
                       f"k_c (|d| - L) = {sc.cable.stiffness * (d - L):.3g} N")
    return out
