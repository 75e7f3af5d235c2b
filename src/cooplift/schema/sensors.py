"""``[sensors]``: the sensors the controllers see (sensor_loop.py)."""

from __future__ import annotations

from typing import Annotated, Optional

from pydantic import Field

from .base import NonNeg, Pos, Vec3, _Model


class ImuSensor(_Model):
    """The IMU (sensors.Imu; densities as in IEEE Std 952): its gyroscope gives the loops' body
    rates, its accelerometer the velocity estimate between motion-capture samples."""

    rate: Pos = 500.0               # sample rate (Hz)
    gyro_noise: NonNeg = 0.0        # white-noise density N (rad/s/sqrt(Hz))
    gyro_random_walk: NonNeg = 0.0  # bias random-walk density K (rad/s^2/sqrt(Hz))
    gyro_bias: Vec3 = [0.0, 0.0, 0.0]    # initial bias (rad/s)
    accel_noise: NonNeg = 0.0       # white-noise density (m/s^2/sqrt(Hz))
    accel_random_walk: NonNeg = 0.0  # bias random-walk density (m/s^3/sqrt(Hz))
    accel_bias: Vec3 = [0.0, 0.0, 0.0]   # initial bias (m/s^2)


class MocapSensor(_Model):
    """Motion capture of each agent's position and attitude (sensors.Mocap); the velocity is
    the difference of successive positions, low-pass filtered, or with an IMU blended with the
    accelerometer's (a complementary filter, crossover ``velocity_cutoff``; sensor_loop.py)."""

    rate: Pos = 100.0               # sample rate (Hz)
    position_std: NonNeg = 0.0      # per axis (m)
    attitude_std: NonNeg = 0.0      # per body axis (rad)
    latency: NonNeg = 0.0           # from the sample to its release (s)
    # the velocity's low pass, or with an IMU the crossover to the accelerometer (Hz); none:
    # each new difference replaces the estimate
    velocity_cutoff: Optional[Pos] = None


class ForceSensor(_Model):
    """A force sensor at each contact (sensors.ForceSensor): noise, then a first-order low pass."""

    rate: Pos = 500.0               # sample rate (Hz)
    std: NonNeg = 0.0               # per axis (N)
    cutoff: Optional[Pos] = None    # of the low pass (Hz); none: no filter


class Sensors(_Model):
    """The sensors the controllers see instead of the state (sensor_loop.py). A sensor left
    out measures its quantities exactly at the controller's samples."""

    seed: Annotated[int, Field(ge=0)] = 0   # of every sensor's noise, per agent and sensor
    imu: Optional[ImuSensor] = None
    mocap: Optional[MocapSensor] = None
    force: Optional[ForceSensor] = None
    # motion capture of the rigid payload (the Ch. 5 law reads its attitude, angular velocity
    # and velocity): the angular velocity is the difference of successive attitudes, as the
    # velocity is of positions, low-pass filtered at ``velocity_cutoff``
    payload: Optional[MocapSensor] = None
