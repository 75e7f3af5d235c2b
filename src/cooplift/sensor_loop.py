"""Sensors in the loop: what the controllers see with ``[sensors]``, and the run that feeds it.

Once per control period (``[control] rate``) the sensors of each agent sample the true state,
their outputs go into the ``Sensed`` record the compiled controllers read (sensing.py), the
controllers run once, and the plant is stepped with their input held (integrate.fixed_step
with ``hold``, one call per period). The sensor models are those of sensors.py, each agent's
with its own generator spawned from ``[sensors] seed``:

* motion capture (sensors.Mocap) gives the position x_m and attitude R_m (for the PD loop its
  ZYX Euler angles, geometry.R_to_euler);
* the gyroscope (sensors.Imu) gives the body rates Omega_m (for the PD loop the Euler rates
  Phi' = W(Phi_m)^-1 Omega_m, (2.12) inverted);
* the velocity is a complementary filter of both: at each IMU sample it is propagated by the
  accelerometer, v <- v + h (R_m a_m + g_vec), h = 1 / rate_imu, and at each new motion-capture
  release pulled towards the difference v_k = (x_m,k - x_m,k-1) rate_m,
  v <- v + (1 - exp(-2 pi f_c / rate_m)) (v_k - v), f_c = ``velocity_cutoff`` (the crossover:
  below it motion capture, above it the accelerometer). Without an IMU this is a first-order
  low pass of the difference. The accelerometer's sample is the mean acceleration over its
  sample period (an IMU's delta-velocity output), from the true velocity change, in the body
  frame at the sample; so integrated it has no drift of its own beyond its noise and bias;
* the contact-force sensor (sensors.ForceSensor) gives f_m;
* motion capture of a rigid payload (``[sensors.payload]``, sensors.Mocap) gives its position
  and attitude, and its velocity and angular velocity are the differences of successive
  releases, v_k = (x_k - x_k-1) rate and omega_k = log(R_k R_k-1^T) rate (the inertial-frame
  angular velocity, R' = hat(omega) R), each low-pass filtered as the agents' velocity
  without an IMU. Without it the Ch. 5 law reads the payload's true state.

A sensor left out of ``[sensors]`` measures its quantities exactly (an ideal sensor at the
controller's samples); with none, a run is bitwise the sampled-controller run without
sensors. Before its first release (latency) motion capture reports the initial state, which
a team placed at rest knows. Every sensor rate divides the control rate (schema), so each
sample falls on a control sample.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from . import integrate
from .geometry import R_to_euler, euler_body_rates, euler_rates, euler_rot, quat_to_R
from .sensing import (M_EUL, M_EUL1, M_F, M_OM, M_R, M_V, M_X, MP_OM, MP_Q, MP_V, MP_X,
                      NM)
from .sensors import ForceSensor, Imu, ImuParams, Mocap
from .signals import AGENT_OFFSET, NS_AGENT
from .state import ATT, OMC, QC, VC, XC, V, X


def _low_pass(mocap):
    """The gain of a motion capture's velocity low pass per release, 1 - exp(-2 pi f_c /
    rate) (1: none, each new difference replaces the estimate)."""
    if mocap.velocity_cutoff is None:
        return 1.0
    return 1.0 - np.exp(-2.0 * np.pi * mocap.velocity_cutoff / mocap.rate)


class Suite:
    """Every agent's sensors of a scenario (``sc.sensors``); :meth:`sample` writes what the
    controllers see into ``p.sensed.values``."""

    def __init__(self, sc, p, y0):
        cfg, n, dt = sc.sensors, sc.n, sc.simulation.dt
        self.n, self.na = n, p.core.na
        self.model = "euler" if p.euler is not None else (
            "rotation" if p.rotation is not None else "ideal")
        self.rows = p.sensed.values[:n * NM].reshape(n, NM)   # views: written in place
        self.payload_row = p.sensed.values[n * NM:]
        seeds = np.random.SeedSequence(cfg.seed).spawn(3 * n + 1)
        imu, mocap, force = cfg.imu, cfg.mocap, cfg.force
        self.imu = [Imu(ImuParams(rate=imu.rate, gyro_noise=imu.gyro_noise,
                                  gyro_random_walk=imu.gyro_random_walk,
                                  gyro_bias=tuple(imu.gyro_bias), accel_noise=imu.accel_noise,
                                  accel_random_walk=imu.accel_random_walk,
                                  accel_bias=tuple(imu.accel_bias)), dt, seeds[3 * i],
                        sc.simulation.gravity) for i in range(n)] if imu else None
        self.gravity = np.array([0.0, 0.0, -sc.simulation.gravity])
        self.mocap = [Mocap(mocap.rate, mocap.position_std, mocap.attitude_std, mocap.latency,
                            dt, seeds[3 * i + 1]) for i in range(n)] if mocap else None
        self.force = [ForceSensor(force.rate, force.std, force.cutoff, dt, seeds[3 * i + 2])
                      for i in range(n)] if force else None
        truth = [self._truth(y0, i) for i in range(n)]
        self.initial = [(x.copy(), v.copy(), R.copy()) for x, v, R, *_ in truth]
        self.imu_out = [None] * n
        self.v_at_imu = [v for _, v, _ in self.initial]   # the true v at the last IMU sample
        if mocap:
            self.alpha = _low_pass(mocap)
            self.released = [None] * n
            self.x_prev = [x for x, _, _ in self.initial]
            self.v_hat = [v for _, v, _ in self.initial]
        # the rigid payload's pose, for the Ch. 5 law
        self.pay = p.core.payload_at if p.rigid is not None else -1
        self.payload = None
        if self.pay >= 0:
            b = self.pay
            self.payload_hat = [y0[b + XC:b + XC + 3].copy(), y0[b + VC:b + VC + 3].copy(),
                                y0[b + QC:b + QC + 4].copy(), y0[b + OMC:b + OMC + 3].copy()]
        if self.pay >= 0 and cfg.payload is not None:
            m = cfg.payload
            self.payload = Mocap(m.rate, m.position_std, m.attitude_std, m.latency, dt,
                                 seeds[3 * n])
            self.payload_alpha = _low_pass(m)
            self.payload_released = None
            self.payload_prev = (self.payload_hat[0], np.array(quat_to_R(self.payload_hat[2])))

    def _payload(self, t, y):
        """The rigid payload's measured x_c, v_c, q_c, Omega_c: the truth without its motion
        capture, else the last release's pose and the filtered differences."""
        b = self.pay
        x, q = y[b + XC:b + XC + 3], y[b + QC:b + QC + 4]
        if self.payload is None:
            return x, y[b + VC:b + VC + 3], q, y[b + OMC:b + OMC + 3]
        out = self.payload.update(t, x, quat_to_R(q))
        if out is not None and out is not self.payload_released:
            self.payload_released = out
            x_m, R_m = out
            x_prev, R_prev = self.payload_prev
            hat, a, rate = self.payload_hat, self.payload_alpha, self.payload.rate
            w = Rotation.from_matrix(R_m).as_quat()            # [qv, q0]
            q_m = np.array([w[3], w[0], w[1], w[2]])
            if q_m @ hat[2] < 0.0:   # the sign of the last estimate: q and -q are one attitude
                q_m = -q_m
            omega = Rotation.from_matrix(R_m @ R_prev.T).as_rotvec() * rate
            hat[0], hat[2] = x_m, q_m
            hat[1] = hat[1] + a * ((x_m - x_prev) * rate - hat[1])
            hat[3] = hat[3] + a * (omega - hat[3])
            self.payload_prev = (x_m, R_m)
        return tuple(self.payload_hat)

    def _truth(self, y, i):
        """Agent i's true x, v, R (3, 3), Omega, and (Euler model) Phi, Phi'."""
        b = i * self.na
        x, v = y[b + X:b + X + 3], y[b + V:b + V + 3]
        if self.model == "euler":
            Phi, Phi_dot = y[b + ATT:b + ATT + 3], y[b + ATT + 3:b + ATT + 6]
            return (x, v, np.array(euler_rot(Phi)), np.array(euler_body_rates(Phi, Phi_dot)), Phi,
                    Phi_dot)
        if self.model == "rotation":
            return (x, v, y[b + ATT:b + ATT + 9].reshape(3, 3), y[b + ATT + 9:b + ATT + 12],
                    None, None)
        return x, v, np.eye(3), np.zeros(3), None, None

    def _mocap(self, t, i, x, R, accel):
        """Agent i's motion-capture position and attitude, and the velocity estimate updated
        by the new accelerometer sample ``accel`` (None: none) and a new release."""
        out = self.mocap[i].update(t, x, R)
        x_m, R_m = (self.initial[i][0], self.initial[i][2]) if out is None else out
        if accel is not None:
            self.v_hat[i] = self.v_hat[i] + (R_m @ accel + self.gravity) / self.imu[i].rate
        if out is not None and out is not self.released[i]:
            self.released[i] = out
            v_k = (x_m - self.x_prev[i]) * self.mocap[i].rate
            self.v_hat[i] = self.v_hat[i] + self.alpha * (v_k - self.v_hat[i])
            self.x_prev[i] = x_m
        return x_m, self.v_hat[i], R_m

    def sample(self, t, y, sig):
        """Sample every sensor at (t, y), ``sig`` the plant's signal row there (its contact
        forces), and write the measurements."""
        for i in range(self.n):
            x, v, R, Om, Phi, Phi_dot = self._truth(y, i)
            f = sig[i * NS_AGENT + AGENT_OFFSET["f"]:][:3]
            accel = None
            if self.imu is not None:
                imu = self.imu[i]
                out = imu.update(t, R, (v - self.v_at_imu[i]) * imu.rate, Om)
                if out is not self.imu_out[i]:   # a new sample
                    self.imu_out[i], self.v_at_imu[i], accel = out, v.copy(), out[0]
                Om = out[1]
            if self.mocap is not None:
                x, v, R = self._mocap(t, i, x, R, accel)
            if self.force is not None:
                f = self.force[i].update(t, f)
            row = self.rows[i]
            row[M_X:M_X + 3], row[M_V:M_V + 3], row[M_F:M_F + 3] = x, v, f
            row[M_R:M_R + 9], row[M_OM:M_OM + 3] = np.ravel(R), Om
            if self.model == "euler":
                if self.mocap is None and self.imu is None:   # exact: the states themselves
                    row[M_EUL:M_EUL + 3], row[M_EUL1:M_EUL1 + 3] = Phi, Phi_dot
                else:
                    Phi_m = R_to_euler(R) if self.mocap is not None else Phi
                    row[M_EUL:M_EUL + 3] = Phi_m
                    row[M_EUL1:M_EUL1 + 3] = euler_rates(Phi_m, Om)
        if self.pay >= 0:
            x, v, q, Om = self._payload(t, y)
            row = self.payload_row
            row[MP_X:MP_X + 3], row[MP_V:MP_V + 3], row[MP_Q:MP_Q + 4] = x, v, q
            row[MP_OM:MP_OM + 3] = Om


def run(p, y0, sim, hold, progress, suite, n_out, stride, edges):
    """The run of ``p`` from ``y0`` with the sensors of ``suite``: per control period of
    ``hold`` steps, the sensors sampled, the controllers once, the plant stepped with the
    input held; ``n_out`` output rows every ``stride`` steps in chunks split at ``edges``, as
    simulate._integrate's, with the same step times, so that ideal sensors give its bits.
    Returns (T, Y, S, status, steps)."""
    tableau = integrate.TABLEAUX[sim.method]
    T = np.empty(n_out)
    Y = np.empty((n_out, y0.size))
    S = np.full((n_out, integrate.signal_width(p)), np.nan)
    y = y0
    # the plant's outputs at t = 0, for the first samples (the controllers' part of this row,
    # on measurements not yet written, is not used)
    sig = integrate.fixed_step(y0, 0.0, sim.dt, 1, 1, p, tableau)[2][0]
    status, steps = np.zeros(4), 0
    for a, b in zip(edges[:-1], edges[1:]):
        t0 = a * sim.output_dt
        t = t0
        for k in range(a, b):
            T[k] = t0 + (k - a) * stride * sim.dt   # the grid of fixed_step's rows
            Y[k] = y
            for j in range(stride // hold):
                suite.sample(t, y, sig)
                _, Yc, Sc, rows, status = integrate.fixed_step(y, t, sim.dt, 2, hold, p, tableau,
                                                               hold=hold)
                if j == 0:
                    S[k] = Sc[0]
                if rows < 2 or status[0] != 0:
                    return T[:k + 1], Y[:k + 1], S[:k + 1], status, steps
                y, sig = Yc[1], Sc[1]
                steps += hold
                for _ in range(hold):   # the time as the kernel accumulates it
                    t += sim.dt
        if progress is not None:
            progress(b / (n_out - 1))
    T[-1], Y[-1] = t0 + (n_out - 1 - a) * stride * sim.dt, y
    suite.sample(t, y, sig)   # the last row's log: what the controllers would command there
    S[-1] = integrate.fixed_step(y, T[-1], sim.dt, 1, 1, p, tableau)[2][0]
    return T, Y, S, status, steps
