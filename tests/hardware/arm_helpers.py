"""Helpers shared by the hardware tests."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

from cooplift.hardware.emulator import toolchain_missing


def require_toolchain(reason: str | None = None) -> None:
    """Skips without the AVR toolchain and simavr, but fails under CI=true."""
    reason = toolchain_missing() if reason is None else reason
    if reason is None:
        return
    if os.environ.get("CI") == "true":
        pytest.fail(f"CI=true and the firmware toolchain is missing: {reason}")
    pytest.skip(reason)


def make_run(run_dir: Path, duration: float = 2.0, n_agents: int = 2, dt: float = 0.01,
             amplitude_deg: float = 30.0, beyond_limits: bool = False) -> Path:
    """A synthetic aerial-manipulator run: trajectory.npz with t and joint_angles."""
    run_dir.mkdir(parents=True, exist_ok=True)
    t = np.arange(0.0, duration + dt / 2, dt)
    q = np.zeros((t.size, n_agents, 2))
    for i in range(n_agents):
        q[:, i, 0] = np.radians(amplitude_deg) * np.sin(2 * np.pi * 0.5 * t + i)
        q[:, i, 1] = np.radians(amplitude_deg / 2) * (1 - np.cos(2 * np.pi * 0.5 * t))
    if beyond_limits:  # joint 1 swings to 120 deg, past the servo's 90
        q[:, 0, 0] = np.radians(120.0) * np.sin(np.pi * t / duration)
    np.savez(run_dir / "trajectory.npz", t=t, joint_angles=q)
    return run_dir
