"""Protocol v1 (docs/hardware-protocol.md) against the emulated firmware and the reference.

Every test here runs twice: on the compiled firmware inside simavr (the implementation
of record) and on cooplift.hardware.ReferenceArm (which must agree with it).
"""

from __future__ import annotations

import time

from cooplift.hardware import ArmClient, protocol as P


def exchange(arm: ArmClient, data: bytes, n: int = 1, timeout: float = 1.0) -> list[str]:
    """Writes raw bytes and returns the next n lines (events included)."""
    arm.write_raw(data)
    lines = []
    for _ in range(n):
        line = arm.read_line(timeout)
        assert line is not None, f"no reply to {data!r} (got {lines})"
        lines.append(line)
    return lines


def assert_silent(arm: ArmClient, wait: float = 0.1) -> None:
    assert arm.read_line(wait) is None


ROUND_TRIPS = [
    (b"V #1\n", "OK V 1 0 #1"),
    (b"Q #2\n", "OK Q 0 0 0 0 0 0 0 #2"),
    (b"J 1 450 #3\n", "OK J 1 450 #3"),
    (b"J 2 -300 #4\n", "OK J 2 -300 #4"),
    (b"P 125 -75 #5\n", "OK P 125 -75 #5"),
    (b"G 40 #6\n", "OK G 40 #6"),
    (b"S 3 90 #7\n", "OK S 3 90 #7"),
    (b"W 2000 #8\n", "OK W 2000 #8"),
    (b"W 0 #9\n", "OK W 0 #9"),
    (b"X #10\n", "OK X #10"),
    (b"V\n", "OK V 1 0"),  # the tag is optional
    (b"j1,450\r\n", "OK J 1 450"),  # lower case, commas, CRLF
    (b"J+1 +0 #65535\n", "OK J 1 0 #65535"),
]


def test_round_trip_of_every_command(arm):
    for line, expected in ROUND_TRIPS:
        assert exchange(arm, line) == [expected], line


def test_state_reports_targets_and_flags(arm):
    arm.set_speed(1, 375)
    arm.set_speed(2, 375)
    arm.set_speed(3, 375)
    arm.set_pose(12.3, -45.6)
    arm.set_gripper(30)
    time.sleep(0.4)  # 45.6 deg at 375 deg/s: 0.12 s
    st = arm.state()
    assert st.joints_deg == (12.3, -45.6) == st.target_deg
    assert st.gripper_pct == 30 == st.target_gripper_pct
    assert st.flags == 0
    assert arm.stop().line.startswith("OK X")
    assert arm.state().stopped


ERRORS = [
    (b"Z 1 #1\n", "ERR 1 UNKNOWN #1"),
    (b" V #2\n", "ERR 1 UNKNOWN #2"),  # the letter comes first
    (b"#3\n", "ERR 1 UNKNOWN #3"),
    (b"J 1 4x #4\n", "ERR 2 SYNTAX #4"),
    (b"J 1 --5 #5\n", "ERR 2 SYNTAX #5"),
    (b"J 1 - #6\n", "ERR 2 SYNTAX #6"),
    (b"J 1 4.5 #7\n", "ERR 2 SYNTAX #7"),
    (b"J 1 450 #\n", "ERR 2 SYNTAX"),  # a bad tag is not echoed
    (b"J 1 450 #70000\n", "ERR 2 SYNTAX"),
    (b"J 1 450 #-1\n", "ERR 2 SYNTAX"),
    (b"J 1 450 #1 2\n", "ERR 2 SYNTAX"),
    (b"J 1 #8\n", "ERR 3 ARGS #8"),
    (b"J 1 2 3 #9\n", "ERR 3 ARGS #9"),
    (b"J 1 2 3 4 5 #10\n", "ERR 3 ARGS #10"),
    (b"Q 1 #11\n", "ERR 3 ARGS #11"),
    (b"P #12\n", "ERR 3 ARGS #12"),
    (b"J 3 100 #13\n", "ERR 4 INDEX #13"),
    (b"J 0 100 #14\n", "ERR 4 INDEX #14"),
    (b"S 4 100 #15\n", "ERR 4 INDEX #15"),
    (b"J 1 \x00450 #16\n", "ERR 6 LOST"),  # NUL: the device's mark of a lost byte
    (b"J 1 \xff450 #17\n", "ERR 6 LOST"),  # not ASCII: garbled on the line
    (b"\x01\x02\n", "ERR 1 UNKNOWN"),
]


def test_malformed_lines_get_typed_errors_and_change_nothing(arm):
    for line, expected in ERRORS:
        assert exchange(arm, line) == [expected], line
    st = arm.state()
    assert st.target_deg == (0.0, 0.0) and st.flags == 0
    assert arm.version() == (1, 0)


def test_empty_lines_are_ignored(arm):
    assert exchange(arm, b"\n\r\n\nV #5\n") == ["OK V 1 0 #5"]
    assert_silent(arm)


def test_partial_lines_are_reassembled(arm):
    arm.write_raw(b"J 1 4")
    assert_silent(arm, 0.15)  # nothing happens before the newline
    assert exchange(arm, b"50 #3\n") == ["OK J 1 450 #3"]
    for byte in b"P 10 -20 #4\n":  # one byte at a time
        arm.write_raw(bytes([byte]))
        time.sleep(0.002)
    assert arm.read_line(1.0) == "OK P 10 -20 #4"


def test_overlong_lines_are_rejected_once(arm):
    longest = b"J 1 " + b"0" * (P.LINE_MAX - 7) + b"450"
    assert len(longest) == P.LINE_MAX
    assert exchange(arm, longest + b"\n") == ["OK J 1 450"]
    assert exchange(arm, longest + b"0\n") == ["ERR 5 LONG"]
    assert exchange(arm, b"J 2 " + b"9" * 500 + b" #1\n") == ["ERR 5 LONG"]
    assert_silent(arm)
    assert arm.state().target_deg == (45.0, 0.0)  # the long lines did nothing


CLAMPS = [
    (b"J 1 1200 #1\n", "CL J 1 900 #1"),
    (b"J 2 -5000 #2\n", "CL J 2 -900 #2"),
    (b"J 1 900 #3\n", "OK J 1 900 #3"),  # the limit itself is in range
    (b"J 1 99999999999 #4\n", "CL J 1 900 #4"),  # huge numbers saturate, then clamp
    (b"P 2000 -300 #5\n", "CL P 900 -300 #5"),
    (b"G 150 #6\n", "CL G 100 #6"),
    (b"G -5 #7\n", "CL G 0 #7"),
    (b"S 1 0 #8\n", "CL S 1 1 #8"),
    (b"S 2 1000 #9\n", "CL S 2 375 #9"),
    (b"W 10 #10\n", "CL W 50 #10"),
    (b"W 100000 #11\n", "CL W 60000 #11"),
]


def test_out_of_range_values_are_clamped_and_reported(arm):
    for line, expected in CLAMPS:
        assert exchange(arm, line) == [expected], line
    st = arm.state()
    assert st.target_deg == (90.0, -30.0) and st.target_gripper_pct == 0
    r = arm.set_joint(2, -123.4)
    assert r.clamped and r.values == (2, -900)


def test_rate_limiter_moves_at_the_set_speed(arm):
    arm.set_speed(1, 100)
    t0 = time.monotonic()
    arm.set_joint(1, 60)
    time.sleep(0.25)
    t1 = time.monotonic()
    st = arm.state()
    t2 = time.monotonic()
    assert st.moving and st.target_deg[0] == 60.0
    # 100 deg/s, one 2-degree step per 20 ms frame: within a frame of the ideal ramp.
    assert 100 * (t1 - t0) - 4 <= st.joints_deg[0] <= 100 * (t2 - t0) + 4
    time.sleep(0.5)
    st = arm.state()
    assert st.joints_deg[0] == 60.0 and not st.moving


def test_watchdog_holds_position_when_the_host_goes_silent(arm):
    arm.set_watchdog(200)
    arm.set_speed(1, 20)
    arm.set_joint(1, 90)
    time.sleep(0.6)  # silence: the watchdog trips 0.2 s after the command
    assert arm.read_line(0.5) == "! WDT"
    held = arm.state()
    assert held.watchdog_tripped and not held.moving
    assert held.target_deg == held.joints_deg
    assert 1.0 <= held.joints_deg[0] <= 8.0  # ~20 deg/s * 0.2 s, far from 90
    time.sleep(0.3)
    assert arm.state().joints_deg == held.joints_deg  # still holding
    arm.set_joint(1, 0)  # a new motion command re-arms it and clears the flag
    assert not arm.state().watchdog_tripped


def test_watchdog_stays_quiet_while_the_host_talks_or_when_disabled(arm):
    arm.set_watchdog(200)
    arm.set_speed(1, 20)
    arm.set_joint(1, 90)
    for _ in range(6):
        time.sleep(0.1)
        st = arm.state()  # any valid command counts as a sign of life
        assert not st.watchdog_tripped and st.moving
    arm.set_watchdog(0)
    time.sleep(0.4)
    assert not arm.state().watchdog_tripped
    assert "WDT" not in [e.name for e in arm.events]


def test_burst_of_1000_commands_loses_and_reorders_nothing(arm):
    commands = []
    for i in range(1000):
        if i % 10 == 9:
            commands.append(("Q", ()))
        else:
            commands.append(("J", (1 + i % 2, (i * 7) % 1801 - 900)))
    t0 = time.monotonic()
    replies = arm.pipeline(commands)
    elapsed = time.monotonic() - t0
    assert len(replies) == 1000
    for (cmd, args), r in zip(commands, replies, strict=True):
        assert r.status == "OK" and r.command == cmd
        if cmd == "J":
            assert r.values == args
    assert elapsed < 15, elapsed
    assert arm.version() == (1, 0)
