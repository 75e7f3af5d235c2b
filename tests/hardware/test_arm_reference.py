"""The pure-Python reference device on a simulated clock: exact frame and watchdog timing."""

from __future__ import annotations

from cooplift.hardware import ReferenceArm


class Clock:
    def __init__(self):
        self.t = 0.0

    def __call__(self) -> float:
        return self.t


def say(arm: ReferenceArm, line: str) -> str:
    arm.feed(line.encode() + b"\n")
    return arm.read().decode()


def test_boot_banner():
    assert ReferenceArm(Clock()).read() == b"! BOOT 1 0\n"


def test_rate_limiter_steps_once_per_20ms_frame():
    clock = Clock()
    arm = ReferenceArm(clock)
    arm.read()
    say(arm, "W 0")  # no watchdog: the last query comes after 5 s of silence
    say(arm, "S 1 100")  # 2 deg per frame
    say(arm, "J 1 300")
    clock.t = 0.1001  # 5 frames
    assert say(arm, "Q") == "OK Q 100 0 0 300 0 0 1\n"
    clock.t = 0.1999  # 9 frames
    assert say(arm, "Q") == "OK Q 180 0 0 300 0 0 1\n"
    clock.t = 5.0
    assert say(arm, "Q") == "OK Q 300 0 0 300 0 0 0\n"


def test_positions_round_half_away_from_zero():
    clock = Clock()
    arm = ReferenceArm(clock)
    say(arm, "S 2 1")  # 2 cdeg per frame
    say(arm, "J 2 -900")
    clock.t = 0.0501  # 2 frames: -4 cdeg -> -0.4 deg -> "-0" tenths
    assert say(arm, "Q").split()[3] == "0"
    clock.t = 0.0601  # 3 frames: -6 cdeg rounds to -1 tenth
    assert say(arm, "Q").split()[3] == "-1"


def test_watchdog_trips_exactly_after_the_timeout_and_holds():
    clock = Clock()
    arm = ReferenceArm(clock)
    arm.read()
    say(arm, "W 100")
    say(arm, "S 1 50")  # 1 deg per frame
    clock.t = 0.001
    say(arm, "J 1 900")
    clock.t = 0.1005
    assert arm.read() == b""  # 99.5 ms of silence: not yet
    clock.t = 0.1015
    assert arm.read() == b"! WDT\n"
    clock.t = 1.0
    # Held at the position of the trip (5 frames in 0.1 s), watchdog flag set.
    assert say(arm, "Q") == "OK Q 50 0 0 50 0 0 2\n"
    clock.t = 2.0
    assert arm.read() == b""  # disarmed until the next motion command
    say(arm, "G 10")
    assert "OK Q 50 0 0 50 0 10 1" in say(arm, "Q")


def test_stop_holds_and_flags():
    clock = Clock()
    arm = ReferenceArm(clock)
    say(arm, "J 1 900")
    clock.t = 0.0401  # 2 frames at the default 180 deg/s: 7.2 deg
    assert say(arm, "X") == "OK X\n"
    assert say(arm, "Q") == "OK Q 72 0 0 72 0 0 4\n"
