"""Fixtures of the hardware tests: the emulated firmware and the reference device.

Tests that need the AVR toolchain and simavr skip when they are missing, except under
CI=true, where a missing toolchain is a failure (firmware/install-deps.sh installs it).
"""

from __future__ import annotations

from pathlib import Path

import pytest

from arm_helpers import require_toolchain
from cooplift.hardware import ArmClient
from cooplift.hardware.emulator import EmulatedArm, build

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="session")
def firmware_build() -> tuple[Path, Path]:
    """(elf, bridge), built once per test session."""
    require_toolchain()
    return build(ROOT)


@pytest.fixture
def emulator(firmware_build) -> EmulatedArm:
    """A fresh emulated device per test (its state starts from reset)."""
    emu = EmulatedArm(ROOT, pulses=True)
    with emu:
        yield emu


@pytest.fixture(params=["firmware", "reference"])
def port(request) -> str:
    """Each protocol test runs on the emulated firmware and on the Python reference."""
    if request.param == "firmware":
        return request.getfixturevalue("emulator").port
    return "armref://"


@pytest.fixture
def arm(port) -> ArmClient:
    with ArmClient(port, timeout=1.0) as client:
        yield client
