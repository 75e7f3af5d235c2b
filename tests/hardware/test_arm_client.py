"""The host client on its own: retries, timeouts, stale replies, typed errors, codecs.

These run without the emulator: on pyserial's loop://, on the reference device
(armref://) and on a scripted serial-like object that misbehaves on purpose.
"""

from __future__ import annotations

import math
import re
import time

import pytest
import serial

from cooplift.hardware import (ArmClient, ArmCommandError, ArmConnectionError,
                               ArmProtocolError, ArmTimeout, ErrorCode, Event, Reply,
                               ReferenceArm)
from cooplift.hardware import protocol as P
from cooplift.hardware.client import ArmState


class ScriptedPort:
    """A serial-like object; ``respond(line, index)`` returns [(delay_s, bytes)] per line."""

    def __init__(self, respond):
        self.respond = respond
        self.timeout = None
        self.written: list[bytes] = []
        self._scheduled: list[tuple[float, bytes]] = []
        self._out = bytearray()

    def write(self, data: bytes) -> int:
        for line in bytes(data).split(b"\n")[:-1]:
            self.written.append(line)
            now = time.monotonic()
            for delay, reply in self.respond(line, len(self.written) - 1):
                self._scheduled.append((now + delay, reply))
        return len(data)

    def _release(self) -> None:
        now = time.monotonic()
        self._scheduled.sort(key=lambda x: x[0])
        while self._scheduled and self._scheduled[0][0] <= now:
            self._out += self._scheduled.pop(0)[1]

    @property
    def in_waiting(self) -> int:
        self._release()
        return len(self._out)

    def read(self, n: int = 1) -> bytes:
        end = time.monotonic() + (self.timeout or 0)
        while self.in_waiting == 0 and time.monotonic() < end:
            time.sleep(0.001)
        data = bytes(self._out[:n])
        del self._out[:n]
        return data

    def close(self) -> None:
        pass


def reference_brain(drop=(), delay=None, damage=()):
    """respond() backed by a ReferenceArm: drop or delay the reply to some writes."""
    arm = ReferenceArm()
    arm.read()  # the boot banner

    def respond(line: bytes, i: int):
        if i in damage:
            return [(0, b"ERR 6 LOST\n")]
        arm.feed(line + b"\n")
        out = arm.read()
        if i in drop:
            return []
        return [((delay or {}).get(i, 0), out)]

    return respond


def test_timeout_after_every_retry():
    port = ScriptedPort(lambda line, i: [])
    arm = ArmClient(port, sync=False, timeout=0.1, retries=2)
    t0 = time.monotonic()
    with pytest.raises(ArmTimeout, match="3 attempts"):
        arm.request("V")
    assert len(port.written) == 3
    assert 0.25 < time.monotonic() - t0 < 1.0


def test_retry_recovers_a_lost_reply():
    port = ScriptedPort(reference_brain(drop={0}))
    arm = ArmClient(port, sync=False, timeout=0.1, retries=2)
    r = arm.set_joint(1, 45)
    assert r.values == (1, 450) and r.tag == 1
    assert port.written == [b"J 1 450 #0", b"J 1 450 #1"]


def test_late_reply_to_an_earlier_attempt_is_dropped():
    port = ScriptedPort(reference_brain(delay={0: 0.3}))
    arm = ArmClient(port, sync=False, timeout=0.1, retries=2)
    assert arm.set_joint(1, 10).tag == 1  # the retry's answer
    time.sleep(0.35)  # now the late "OK J 1 100 #0" sits in front of the next reply
    r = arm.set_joint(2, 20)
    assert r.values == (2, 200) and r.tag == 2


def test_a_damaged_line_is_resent_at_once():
    port = ScriptedPort(reference_brain(damage={0}))
    arm = ArmClient(port, sync=False, timeout=5.0, retries=1)
    t0 = time.monotonic()
    assert arm.version() == (1, 0)
    assert time.monotonic() - t0 < 1.0  # did not wait for the 5 s timeout
    assert len(port.written) == 2


def test_error_reply_raises_command_error():
    with ArmClient("armref://") as arm:
        with pytest.raises(ArmCommandError) as e:
            arm.request("J", 3, 0)
        assert e.value.code is ErrorCode.INDEX
        assert e.value.reply.line == "ERR 4 INDEX #1"


def test_garbage_from_the_device_raises_protocol_error():
    # loop:// echoes the command itself, which is no valid reply.
    with ArmClient("loop://", sync=False, timeout=0.1, retries=1) as arm:
        with pytest.raises(ArmProtocolError, match="unparseable"):
            arm.request("V")


def test_events_and_replies_on_a_pyserial_port():
    port = serial.serial_for_url("loop://", timeout=0.01)
    port.write(b"! BOOT 1 0\n! WDT\nOK V 1 0 #0\n")
    arm = ArmClient(port, sync=False)
    assert arm.version() == (1, 0)
    assert [e.name for e in arm.events] == ["BOOT", "WDT"]
    port.close()


def test_sync_skips_boot_noise():
    def respond(line, i):
        if i == 0:  # a board that is still booting answers the first try with noise
            return [(0, b"\xff\xfe\x00garbage\n! BOOT 1 0\n")]
        return reference_brain()(line, 0)

    arm = ArmClient(ScriptedPort(respond), timeout=0.1, open_timeout=2.0)
    assert arm.version() == (1, 0)


def test_sync_rejects_another_major_version():
    def respond(line, i):
        tag = line.split(b"#")[1].decode() if b"#" in line else "0"
        return [(0, f"OK V 2 0 #{tag}\n".encode())]

    with pytest.raises(ArmProtocolError, match="protocol 2.0"):
        ArmClient(ScriptedPort(respond), timeout=0.1)


def test_sync_times_out_on_a_silent_device():
    with pytest.raises(ArmTimeout, match="firmware running"):
        ArmClient(ScriptedPort(lambda line, i: []), timeout=0.1, open_timeout=0.3)


def test_unopenable_ports_raise_connection_error():
    with pytest.raises(ArmConnectionError):
        ArmClient("/dev/does-not-exist-cooplift")
    with pytest.raises(ArmConnectionError):
        ArmClient("bogus://x")
    with pytest.raises(ArmConnectionError):
        ArmClient("armref://extra")


def test_bad_input_is_refused_before_sending():
    with ArmClient("armref://") as arm:
        for call in (lambda: arm.set_pose(math.nan, 0), lambda: arm.set_joint(3, 0),
                     lambda: arm.set_joint(1, 1e9), lambda: arm.set_speed(4, 100),
                     lambda: arm.set_gripper(math.inf), lambda: arm.send_line("J 1 4.5"),
                     lambda: arm.send_line("Z 1"), lambda: arm.send_line("J 1"),
                     lambda: arm.send_line("")):
            with pytest.raises(ValueError):
                call()
        assert arm.set_joint(1, 200).clamped  # out of the servo's range is not an error
        assert arm.send_line("j 2,-50").values == (2, -50)


@pytest.mark.parametrize("args", [(1,), (1, 2, 3), (1, True), (1, 2.5), (1, 10**7)])
def test_encode_command_validates(args):
    with pytest.raises(ValueError):
        P.encode_command("J", args)


def test_encode_command():
    assert P.encode_command("J", (1, -450), 7) == b"J 1 -450 #7\n"
    assert P.encode_command("Q") == b"Q\n"
    longest = P.encode_command("P", (-P.ARG_MAX, -P.ARG_MAX), P.TAG_MAX)
    assert len(longest) - 1 <= P.LINE_MAX
    with pytest.raises(ValueError):
        P.encode_command("Y")
    with pytest.raises(ValueError):
        P.encode_command("V", (), P.TAG_MAX + 1)


def test_parse_line():
    assert P.parse_line(b"OK J 1 450 #3") == Reply("OK", "J", (1, 450), 3, None, "OK J 1 450 #3")
    assert P.parse_line("CL P 900 -900").clamped
    assert P.parse_line("OK X #2").values == ()
    err = P.parse_line("ERR 5 LONG")
    assert err.error is ErrorCode.LONG and err.tag is None and not err.ok
    assert P.parse_line("! WDT") == Event("WDT", (), "! WDT")
    assert P.parse_line("OK Q 1 -2 3 4 5 6 7\r").values == (1, -2, 3, 4, 5, 6, 7)


@pytest.mark.parametrize("bad,message", [
    ("OK", "unparseable line from the device: 'OK'"),
    ("OK J 1 x", "unparseable line"), ("OK J  1", "unparseable line"),
    ("ok v 1 0", "unparseable line"), ("hello", "unparseable line"),
    ("OK Y 1", "reply for unknown command 'Y'"),
    ("ERR 9 FOO", "unknown error code in 'ERR 9 FOO'"),
    ("ERR 2 LONG", "error code 2 named 'LONG', expected"),
    ("OK J 1 #70000", "reply tag 70000 out of range"),
    (b"\xffOK V 1 0", "non-ASCII bytes from the device"),
    (f"OK Q 1 {P.ARG_MAX + 1} 3 4 5 6 7", f"reply value beyond +/-{P.ARG_MAX}"),
])
def test_bad_replies_are_refused_with_their_rule(bad, message):
    with pytest.raises(ArmProtocolError, match=re.escape(message)):
        P.parse_line(bad)


def test_a_reply_of_the_wrong_shape_is_refused():
    short = P.parse_line("OK Q 1 2 3")
    with pytest.raises(ArmProtocolError, match=re.escape("not a state reply: 'OK Q 1 2 3'")):
        ArmState.from_reply(short)


def test_pipeline_notices_a_lost_reply():
    port = ScriptedPort(reference_brain(drop={5}))
    arm = ArmClient(port, sync=False, timeout=0.2)
    with pytest.raises(ArmProtocolError, match="lost or reordered"):
        arm.pipeline([("J", (1, i)) for i in range(20)])


class CountingPort(ScriptedPort):
    """Tracks the bytes of commands written whose replies the client has not read."""

    def __init__(self, respond):
        super().__init__(respond)
        self.unanswered: list[int] = []
        self.worst = 0

    def write(self, data: bytes) -> int:
        self.unanswered += [len(line) + 1 for line in bytes(data).split(b"\n")[:-1]]
        self.worst = max(self.worst, sum(self.unanswered))
        return super().write(data)

    def read(self, n: int = 1) -> bytes:
        data = super().read(n)
        del self.unanswered[: data.count(b"\n")]
        return data


def test_pipeline_keeps_the_device_buffer_from_overflowing():
    port = CountingPort(reference_brain())
    arm = ArmClient(port, sync=False, timeout=0.5)
    replies = arm.pipeline([("J", (1 + i % 2, i)) for i in range(300)])
    assert [r.tag for r in replies] == list(range(300))
    assert [r.values for r in replies] == [(1 + i % 2, i) for i in range(300)]
    assert 0 < port.worst <= P.MAX_IN_FLIGHT < P.RX_BUFFER
