"""Sensors at their own rates: an IMU (accelerometer and gyroscope with white noise and bias
random walk), motion capture (position and attitude with noise and latency), and a contact
force sensor (noise, then a first-order low-pass filter). Each is sampled at its own rate,
its output held between samples (zero-order hold), and draws from its own seeded
``numpy.random.Generator``: the same seed gives the same bits.

These are the rate-based sensor models of issue 21, standalone (docs/vehicles.md). The
closed loop's present measurements, truth plus held Gaussian noise on the velocities and
contact forces the force law sees, are :mod:`cooplift.sensing`'s and unchanged.

Noise conventions (IEEE Std 952 / Kalibr's), continuous-time densities, sample period dt:

    white noise      y_k = x_k + sigma_d n_k,            sigma_d = N / sqrt(dt)
    bias random walk b_{k+1} = b_k + sigma_b n_k,        sigma_b = K sqrt(dt)

with n_k ~ N(0, 1). Their Allan deviations are sigma(tau) = N / sqrt(tau) (slope -1/2) and
sigma(tau) = K sqrt(tau / 3) (slope +1/2) (:func:`allan_deviation`). RotorPy's Imu scales its
white noise by sqrt(rate / 2) instead of sqrt(rate); here a density N means the Allan
deviation N at tau = 1 s.
"""

from __future__ import annotations

import collections
from dataclasses import dataclass

import numpy as np

_EPS = 1e-9   # relative slack on sample times: t = k / rate lands on a sample despite rounding


def _check_rate(name, rate, dt):
    if not rate > 0.0:
        raise ValueError(f"{name}.rate must be > 0 Hz, got {rate}")
    if dt is not None and rate * dt > 1.0 + _EPS:
        raise ValueError(f"{name}.rate {rate} Hz is above the plant's step rate {1.0 / dt:g} Hz")


def _nonneg(name, **values):
    for k, v in values.items():
        if np.any(np.asarray(v, dtype=float) < 0.0):
            raise ValueError(f"{name}.{k} must be >= 0, got {v}")


class _Sampled:
    """A sensor sampled at ``rate`` (Hz): :meth:`update` takes a new sample when t reaches the
    next sample time k / rate, and returns the held output otherwise."""

    name = "sensor"

    def __init__(self, rate, dt, seed):
        _check_rate(self.name, rate, dt)
        self.rate = float(rate)
        self.period = 1.0 / self.rate
        self.rng = np.random.default_rng(seed)
        self._k = 0              # index of the next sample
        self.output = None

    def _due(self, t):
        if t + _EPS * self.period >= self._k * self.period:
            # a plant slower than the sensor is refused; a late call samples once, not twice
            self._k = int(np.floor(t / self.period + _EPS)) + 1
            return True
        return False


@dataclass(frozen=True)
class ImuParams:
    """Densities of an IMU's accelerometer (m/s^2/sqrt(Hz), m/s^3/sqrt(Hz)) and gyroscope
    (rad/s/sqrt(Hz), rad/s^2/sqrt(Hz)); initial biases (m/s^2, rad/s); rate (Hz)."""

    rate: float = 500.0
    accel_noise: float = 0.0
    accel_random_walk: float = 0.0
    gyro_noise: float = 0.0
    gyro_random_walk: float = 0.0
    accel_bias: tuple = (0.0, 0.0, 0.0)
    gyro_bias: tuple = (0.0, 0.0, 0.0)


class Imu(_Sampled):
    """Accelerometer a_m = R^T (a - g_vec) + b_a + white, gyroscope w_m = w + b_w + white, in the
    body frame (the IMU at the centre of mass, aligned with the body), the biases random walks.

    ``update(t, R, a, w)``: R (3, 3) body -> inertial, a (3,) inertial acceleration, w (3,)
    body rates; returns (accel, gyro), held between samples."""

    name = "imu"

    def __init__(self, params: ImuParams, dt=None, seed=None, g=9.81):
        super().__init__(params.rate, dt, seed)
        _nonneg("imu", accel_noise=params.accel_noise, gyro_noise=params.gyro_noise,
                accel_random_walk=params.accel_random_walk,
                gyro_random_walk=params.gyro_random_walk)
        h = self.period
        self.white = np.array([params.accel_noise] * 3 + [params.gyro_noise] * 3) / np.sqrt(h)
        self.walk = np.array([params.accel_random_walk] * 3
                             + [params.gyro_random_walk] * 3) * np.sqrt(h)
        self.bias = np.concatenate([params.accel_bias, params.gyro_bias]).astype(float)
        self.gravity = np.array([0.0, 0.0, -g])

    def update(self, t, R, a, w):
        if self._due(t):
            truth = np.concatenate([np.asarray(R).T @ (np.asarray(a) - self.gravity), w])
            y = truth + self.bias + self.white * self.rng.standard_normal(6)
            self.bias = self.bias + self.walk * self.rng.standard_normal(6)
            self.output = (y[:3], y[3:])
        return self.output


def _exp_so3(phi):
    """Rodrigues: the rotation exp(hat(phi))."""
    a = np.linalg.norm(phi)
    K = np.array([[0.0, -phi[2], phi[1]], [phi[2], 0.0, -phi[0]], [-phi[1], phi[0], 0.0]])
    if a < 1e-12:
        return np.eye(3) + K
    return np.eye(3) + np.sin(a) / a * K + (1.0 - np.cos(a)) / a**2 * (K @ K)


class Mocap(_Sampled):
    """Motion capture: at each sample time t_k = k / rate the truth is measured, position plus
    N(0, position_std^2) per axis and attitude R exp(hat(phi)), phi ~ N(0, attitude_std^2 I)
    (a body-frame rotation error), and the measurement is released ``latency`` s later; the
    output is the last released one (None before the first).

    ``update(t, x, R)`` -> (x_m, R_m) or None."""

    name = "mocap"

    def __init__(self, rate=100.0, position_std=0.0, attitude_std=0.0, latency=0.0, dt=None,
                 seed=None):
        super().__init__(rate, dt, seed)
        _nonneg("mocap", position_std=position_std, attitude_std=attitude_std, latency=latency)
        self.position_std, self.attitude_std = float(position_std), float(attitude_std)
        self.latency = float(latency)
        self._queue = collections.deque()

    def update(self, t, x, R):
        if self._due(t):
            e = self.rng.standard_normal(6)
            xm = np.asarray(x, dtype=float) + self.position_std * e[:3]
            Rm = np.asarray(R, dtype=float) @ _exp_so3(self.attitude_std * e[3:])
            self._queue.append((t + self.latency, xm, Rm))
        while self._queue and self._queue[0][0] <= t + _EPS * self.period:
            _, xm, Rm = self._queue.popleft()
            self.output = (xm, Rm)
        return self.output


class ForceSensor(_Sampled):
    """A contact-force sensor: the sample u_k = f(t_k) + N(0, std^2) per axis, filtered by the
    first-order low pass y' = 2 pi f_c (u - y), exact for u held over a sample:

        y_{k+1} = y_k + (1 - exp(-2 pi f_c / rate)) (u_k - y_k),   y_0 = u_0

    ``cutoff`` f_c (Hz), None or inf: no filter. ``update(t, f)`` -> y (3,)."""

    name = "force_sensor"

    def __init__(self, rate=1000.0, std=0.0, cutoff=None, dt=None, seed=None):
        super().__init__(rate, dt, seed)
        _nonneg("force_sensor", std=std)
        if cutoff is not None and not cutoff > 0.0:
            raise ValueError(f"force_sensor.cutoff must be > 0 Hz, got {cutoff}")
        self.std = float(std)
        self.alpha = 1.0 if cutoff is None else 1.0 - np.exp(-2.0 * np.pi * cutoff / self.rate)

    def update(self, t, f):
        if self._due(t):
            u = np.asarray(f, dtype=float) + self.std * self.rng.standard_normal(3)
            self.output = u if self.output is None else self.output + self.alpha * (u - self.output)
        return self.output


def allan_deviation(y, rate, m):
    """Overlapping Allan deviation of the rate samples y (K,) at averaging times m / rate
    (m: integers >= 1): sigma^2(tau) = < (ybar_{k+m} - ybar_k)^2 > / 2, ybar the means over
    m samples. Returns (tau, sigma)."""
    y = np.asarray(y, dtype=float)
    theta = np.concatenate([[0.0], np.cumsum(y)]) / rate   # the integral of y
    tau = np.asarray(m) / rate
    sigma = np.empty(len(tau))
    for j, (mj, tj) in enumerate(zip(m, tau)):
        d = theta[2 * mj:] - 2.0 * theta[mj:-mj] + theta[:-2 * mj]
        sigma[j] = np.sqrt(np.mean(d * d) / (2.0 * tj * tj))
    return tau, sigma
