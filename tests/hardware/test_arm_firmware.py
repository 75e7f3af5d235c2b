"""The firmware itself: its size, its constants, its servo pulses, its input overflow."""

from __future__ import annotations

import re
import subprocess
import time
from pathlib import Path

import pytest

from arm_helpers import require_toolchain
from cooplift.hardware import ArmClient, protocol as P
from cooplift.hardware.emulator import EmulatedArm

ROOT = Path(__file__).resolve().parents[2]
SKETCH = ROOT / "firmware" / "arm_servo" / "arm_servo.ino"

FLASH_LIMIT = 32 * 1024 - 2 * 1024  # the Nano's bootloader keeps the top 2 KiB
RAM_LIMIT = 2 * 1024


def test_size_is_printed_and_within_the_atmega328p(firmware_build):
    out = subprocess.run(["make", "-C", str(SKETCH.parent), "size-report"],
                         capture_output=True, text=True, check=True).stdout
    m = re.search(r"arm_servo size: flash=(\d+)/(\d+) bytes ram=(\d+)/(\d+) bytes", out)
    assert m, out
    flash, flash_limit, ram, ram_limit = map(int, m.groups())
    assert (flash_limit, ram_limit) == (FLASH_LIMIT, RAM_LIMIT)
    assert 0 < flash <= FLASH_LIMIT
    # Static RAM; the stack and interrupt frames need the rest, so keep a quarter free.
    assert 0 < ram <= RAM_LIMIT * 3 // 4
    assert (SKETCH.parent / "build" / "arm_servo.hex").stat().st_size > 0


def test_missing_toolchain_skips_locally_but_fails_in_ci(monkeypatch):
    monkeypatch.setenv("CI", "false")
    with pytest.raises(pytest.skip.Exception, match="no avr-gcc"):
        require_toolchain("no avr-gcc")
    monkeypatch.setenv("CI", "true")
    with pytest.raises(pytest.fail.Exception, match="CI=true"):
        require_toolchain("no avr-gcc")


def test_firmware_constants_match_the_python_protocol():
    text = SKETCH.read_text()
    defines = dict(re.findall(r"^#define (\w+) (\d+)\w*", text, re.M))
    expected = {
        "PROTO_MAJOR": P.PROTOCOL_VERSION[0], "PROTO_MINOR": P.PROTOCOL_VERSION[1],
        "BAUD": P.BAUDRATE, "LINE_MAX": P.LINE_MAX, "RX_SIZE": P.RX_BUFFER,
        "RATE_MIN_DPS": P.RATE_MIN_DPS, "RATE_MAX_DPS": P.RATE_MAX_DPS,
        "RATE_DEFAULT_DPS": P.RATE_DEFAULT_DPS, "WDT_DEFAULT_MS": P.WDT_DEFAULT_MS,
        "WDT_MIN_MS": P.WDT_MIN_MS, "WDT_MAX_MS": P.WDT_MAX_MS,
        "FLAG_MOVING": P.FLAG_MOVING, "FLAG_WDT": P.FLAG_WDT, "FLAG_STOPPED": P.FLAG_STOPPED,
    }
    assert {k: int(defines[k]) for k in expected} == expected


def _last_pulses(emu: EmulatedArm) -> dict[int, float]:
    return {bit: rows[-1][1] for bit, rows in emu.pulse_widths().items()}


def test_servo_pulses_follow_the_reported_angles(emulator):
    with ArmClient(emulator.port) as arm:
        time.sleep(0.1)
        # At reset: joints at 0 deg (1500 us), gripper open (1050 us), on D9, D10, D11.
        assert _last_pulses(emulator) == pytest.approx({1: 1500, 2: 1500, 3: 1050}, abs=3)
        for s in (1, 2, 3):
            arm.set_speed(s, 375)
        arm.set_pose(30, -45)
        arm.set_gripper(50)
        time.sleep(0.4)
        st = arm.state()
        assert st.joints_deg == (30, -45) and st.gripper_pct == 50
        time.sleep(0.05)
        # 10 us per degree about 1500 us; the gripper spans 1050..1950 us.
        assert _last_pulses(emulator) == pytest.approx({1: 1800, 2: 1050, 3: 1500}, abs=3)
        arm.set_pose(-90, 90)
        time.sleep(0.5)
        assert _last_pulses(emulator)[1] == pytest.approx(600, abs=3)
        assert _last_pulses(emulator)[2] == pytest.approx(2400, abs=3)
    starts = [t for t, _ in emulator.pulse_widths()[1]]
    periods = [b - a for a, b in zip(starts[:-1], starts[1:], strict=True)]
    assert len(periods) > 30
    assert min(periods) == pytest.approx(20_000, abs=5)
    assert max(periods) == pytest.approx(20_000, abs=5)


def test_unthrottled_flood_reports_lost_lines_instead_of_executing_them(emulator):
    """Written without flow control, replies (longer than commands) fall behind and the
    receive ring overflows. No damaged line may be executed: each reply is either the
    right answer to its command or an untagged ERR 6 LOST."""
    with ArmClient(emulator.port, timeout=1.0) as arm:
        sent = {i: (1 + i % 2, (i * 37) % 1801 - 900) for i in range(400)}
        arm.write_raw(b"".join(b"J %d %d #%d\n" % (*sent[i], i) for i in sent))
        answers, lost = {}, 0
        while (line := arm.read_line(0.5)) is not None:
            r = P.parse_line(line)
            if isinstance(r, P.Event):
                continue
            if r.error is P.ErrorCode.LOST:
                assert r.tag is None
                lost += 1
            else:
                assert r.status == "OK" and r.tag in sent and r.tag not in answers, line
                answers[r.tag] = r.values
        assert lost > 0, "the flood should have overflowed the receive ring"
        assert all(answers[t] == sent[t] for t in answers)
        assert len(answers) + lost <= len(sent)
        assert sorted(answers) == list(answers)  # in order
        assert arm.version() == (1, 0)  # and the device is fine afterwards
