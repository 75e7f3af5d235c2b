"""Host client of the arm's servo controller, on pyserial.

    with ArmClient("/dev/ttyUSB0") as arm:      # or a pty, or "armref://", "loop://"
        arm.set_speed(1, 120)
        arm.set_pose(30.0, -15.0)
        print(arm.state())

Every command carries a tag (``#n``) that the device echoes, so a late reply to a
timed-out attempt is recognised and dropped instead of being taken for the answer to
the retry. Every command of the protocol is idempotent, which is what makes retrying
safe.
"""

from __future__ import annotations

import math
import time
from collections import deque
from dataclasses import dataclass
from typing import Iterable, Sequence

import serial

from . import protocol as P
from .errors import ArmCommandError, ArmConnectionError, ArmProtocolError, ArmTimeout
from .protocol import ErrorCode, Event, Reply

# Makes serial_for_url("armref://") open the pure-Python reference device.
if "cooplift.hardware.urlhandler" not in serial.protocol_handler_packages:
    serial.protocol_handler_packages.append("cooplift.hardware.urlhandler")

_POLL_S = 0.02  # a blocking read returns after at most this long, to check deadlines
_MAX_GARBAGE = 4 * P.LINE_MAX  # bytes without a newline before the input is discarded


@dataclass(frozen=True)
class ArmState:
    """The device's answer to ``Q``, in degrees and percent."""

    joints_deg: tuple[float, float]  # rate-limited positions, as the servos are driven
    gripper_pct: int
    target_deg: tuple[float, float]
    target_gripper_pct: int
    flags: int

    @property
    def moving(self) -> bool:
        return bool(self.flags & P.FLAG_MOVING)

    @property
    def watchdog_tripped(self) -> bool:
        return bool(self.flags & P.FLAG_WDT)

    @property
    def stopped(self) -> bool:
        return bool(self.flags & P.FLAG_STOPPED)

    @classmethod
    def from_reply(cls, reply: Reply) -> "ArmState":
        v = reply.values
        if reply.command != "Q" or len(v) != 7:
            raise ArmProtocolError(f"not a state reply: {reply.line!r}")
        return cls((v[0] / 10, v[1] / 10), v[2], (v[3] / 10, v[4] / 10), v[5], v[6])


def _ddeg(deg: float, what: str) -> int:
    """Degrees -> the protocol's integer 0.1 deg; non-finite or absurd values are errors."""
    x = float(deg)
    if not math.isfinite(x):
        raise ValueError(f"{what} must be finite, got {deg!r}")
    v = round(x * 10)
    if abs(v) > P.ARG_MAX:
        raise ValueError(f"{what} = {deg} deg is beyond anything the protocol can carry")
    return v


def _int_arg(x: float, what: str) -> int:
    v = float(x)
    if not math.isfinite(v) or abs(v) > P.ARG_MAX:
        raise ValueError(f"{what} must be finite and within +/-{P.ARG_MAX}, got {x!r}")
    return round(v)


class ArmClient:
    """A connection to the arm's controller.

    port: a device path, a pyserial URL (``loop://``, ``armref://``, ``socket://``...)
    or an already open serial-like object (``read``, ``write``, ``in_waiting``).
    timeout: seconds to wait for each reply; retries: further attempts after a timeout.
    sync: on opening, resynchronise and check the protocol version (``open_timeout``
    covers a real Nano's bootloader, which runs for ~1-2 s after the port opens).
    """

    def __init__(
        self,
        port,
        *,
        baudrate: int = P.BAUDRATE,
        timeout: float = 0.5,
        retries: int = 2,
        sync: bool = True,
        open_timeout: float = 3.0,
    ):
        if timeout <= 0 or retries < 0:
            raise ValueError("timeout must be > 0 and retries >= 0")
        self.timeout = timeout
        self.retries = retries
        self.events: list[Event] = []  # unsolicited lines seen so far (! BOOT, ! WDT)
        self._rx = bytearray()
        self._next_tag = 0
        if isinstance(port, str):
            try:
                self._port = serial.serial_for_url(
                    port, baudrate=baudrate, timeout=_POLL_S, write_timeout=max(timeout, 1.0)
                )
            except (serial.SerialException, ValueError, OSError) as e:
                raise ArmConnectionError(f"cannot open {port}: {e}") from e
            self._owns_port = True
        else:
            self._port = port
            self._port.timeout = _POLL_S
            self._owns_port = False
        self.name = port if isinstance(port, str) else repr(port)
        if sync:
            try:
                self.sync(open_timeout)
            except BaseException:
                self.close()
                raise

    # ------------------------------------------------------------------ plumbing

    def close(self) -> None:
        if self._owns_port and self._port is not None:
            self._port.close()
        self._port = None

    def __enter__(self) -> "ArmClient":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def _write(self, data: bytes) -> None:
        if self._port is None:
            raise ArmConnectionError("the connection is closed")
        try:
            self._port.write(data)
        except (serial.SerialException, OSError) as e:
            raise ArmConnectionError(f"write to {self.name} failed: {e}") from e

    def _readline(self, deadline: float) -> bytes | None:
        """The next line (without newline), or None at the deadline."""
        if self._port is None:
            raise ArmConnectionError("the connection is closed")
        while True:
            i = self._rx.find(b"\n")
            if i >= 0:
                line = bytes(self._rx[:i])
                del self._rx[: i + 1]
                return line
            if len(self._rx) > _MAX_GARBAGE:
                junk = bytes(self._rx)
                self._rx.clear()
                raise ArmProtocolError(f"{len(junk)} bytes without a newline: {junk[:40]!r}...")
            if time.monotonic() >= deadline:
                return None
            try:
                n = self._port.in_waiting
                self._rx += self._port.read(n if n else 1)
            except (serial.SerialException, OSError) as e:
                raise ArmConnectionError(f"read from {self.name} failed: {e}") from e

    def _take_tag(self) -> int:
        tag = self._next_tag
        self._next_tag = (tag + 1) % (P.TAG_MAX + 1)
        return tag

    def _next_message(self, deadline: float) -> Reply | None:
        """The next reply line; events are recorded on the way. None at the deadline."""
        while (line := self._readline(deadline)) is not None:
            msg = P.parse_line(line)
            if isinstance(msg, Event):
                self.events.append(msg)
                continue
            return msg
        return None

    # ------------------------------------------------------------------ requests

    def sync(self, open_timeout: float = 3.0) -> tuple[int, int]:
        """Brings the link to a known state and checks the protocol version.

        A newline ends whatever partial line the device may hold; everything up to the
        answer to ``V`` is discarded (a board that just reset may print noise).
        """
        deadline = time.monotonic() + open_timeout
        while True:
            tag = self._take_tag()
            self._write(b"\n" + P.encode_command("V", (), tag))
            attempt_end = min(deadline, time.monotonic() + min(self.timeout, 0.25))
            while True:
                try:
                    msg = self._next_message(attempt_end)
                except ArmProtocolError:
                    continue  # noise from a board that is still booting
                if msg is None:
                    break
                if msg.tag == tag and msg.command == "V" and len(msg.values) == 2:
                    version = (msg.values[0], msg.values[1])
                    if version[0] != P.PROTOCOL_VERSION[0]:
                        raise ArmProtocolError(
                            f"device speaks protocol {version[0]}.{version[1]}, "
                            f"this client {P.PROTOCOL_VERSION[0]}.x"
                        )
                    return version
            if time.monotonic() >= deadline:
                raise ArmTimeout(
                    f"no answer to V from {self.name} within {open_timeout} s: is the "
                    f"firmware running, at {P.BAUDRATE} baud?"
                )

    def request(self, command: str, *args: int) -> Reply:
        """Sends one command and returns its reply (``OK`` or ``CL``).

        Raises ArmCommandError for an ``ERR`` reply, ArmTimeout when no reply came
        after every retry, ArmProtocolError for a reply that makes no sense.
        """
        garbled: ArmProtocolError | None = None
        for _attempt in range(self.retries + 1):
            tag = self._take_tag()
            self._write(P.encode_command(command, args, tag))
            deadline = time.monotonic() + self.timeout
            while True:
                try:
                    msg = self._next_message(deadline)
                except ArmProtocolError as e:
                    garbled = e  # a damaged reply: wait out this attempt, then retry
                    continue
                if msg is None:
                    break
                if msg.tag == tag:
                    if not msg.ok:
                        raise ArmCommandError(command, msg)
                    if msg.command != command:
                        raise ArmProtocolError(
                            f"reply {msg.line!r} to {command!r} is for another command")
                    return msg
                if msg.tag is None and msg.error in (ErrorCode.LOST, ErrorCode.LONG):
                    break  # our line was damaged on the way in: resend at once
                # Otherwise a late reply to an earlier attempt: drop it.
        if garbled is not None:
            raise ArmProtocolError(f"no valid reply to {command!r}; last problem: {garbled}")
        raise ArmTimeout(
            f"no reply to {command!r} from {self.name} after {self.retries + 1} attempts "
            f"of {self.timeout} s"
        )

    def send_line(self, text: str) -> Reply:
        """Sends a command typed as text (``"J 1 450"``), parsed and re-encoded first."""
        text = text.strip()
        if not text or not text.isascii():
            raise ValueError(f"not a command: {text!r}")
        letter, rest = text[0].upper(), text[1:].replace(",", " ").split()
        try:
            args = [int(a) for a in rest]
        except ValueError:
            raise ValueError(f"arguments of {text!r} must be integers") from None
        P.encode_command(letter, args)  # validates before anything is sent
        return self.request(letter, *args)

    def pipeline(self, commands: Iterable[tuple[str, Sequence[int]]],
                 max_in_flight: int = P.MAX_IN_FLIGHT) -> list[Reply]:
        """Sends many commands back to back and returns their replies, in order.

        At most ``max_in_flight`` bytes of unanswered commands are on the wire at any
        time (the device's receive ring is ``RX_BUFFER`` bytes). Replies must come
        back one per command, in order: a missing, extra or reordered reply raises
        ArmProtocolError, an ERR reply ArmCommandError. No retries.
        """
        todo = iter(commands)
        upcoming: tuple[int, str, bytes] | None = None
        pending: deque[tuple[int, str, int]] = deque()
        in_flight = 0
        replies: list[Reply] = []
        while True:
            batch = bytearray()
            while True:
                if upcoming is None:
                    try:
                        cmd, args = next(todo)
                    except StopIteration:
                        break
                    tag = self._take_tag()
                    upcoming = (tag, cmd, P.encode_command(cmd, tuple(args), tag))
                tag, cmd, data = upcoming
                if pending and in_flight + len(data) > max_in_flight:
                    break
                batch += data
                pending.append((tag, cmd, len(data)))
                in_flight += len(data)
                upcoming = None
            if batch:
                self._write(bytes(batch))
            if not pending:
                return replies
            msg = self._next_message(time.monotonic() + self.timeout)
            tag, cmd, n = pending.popleft()
            if msg is None:
                raise ArmTimeout(f"no reply to {cmd!r} #{tag} ({len(replies)} replies so far)")
            if msg.tag != tag:
                raise ArmProtocolError(
                    f"expected the reply to {cmd!r} #{tag}, got {msg.line!r}: "
                    "a reply was lost or reordered"
                )
            if not msg.ok:
                raise ArmCommandError(cmd, msg)
            replies.append(msg)
            in_flight -= n

    def write_raw(self, data: bytes) -> None:
        """Writes bytes as they are (diagnostics and protocol tests)."""
        self._write(bytes(data))

    def read_line(self, timeout: float | None = None) -> str | None:
        """The next raw line from the device, events included; None after ``timeout``."""
        line = self._readline(time.monotonic() + (self.timeout if timeout is None else timeout))
        return None if line is None else line.decode("ascii", errors="replace")

    # ------------------------------------------------------------------ commands

    def set_joint(self, joint: int, deg: float) -> Reply:
        """Target angle of joint 1 or 2, degrees (clamped by the device to +/-90)."""
        if joint not in P.JOINTS:
            raise ValueError(f"joint must be 1 or 2, got {joint!r}")
        return self.request("J", joint, _ddeg(deg, f"joint {joint} angle"))

    def set_pose(self, q1_deg: float, q2_deg: float) -> Reply:
        """Target angles of both joints at once, degrees."""
        return self.request("P", _ddeg(q1_deg, "joint 1 angle"), _ddeg(q2_deg, "joint 2 angle"))

    def set_gripper(self, pct: float) -> Reply:
        """Gripper closure, percent: 0 open, 100 closed."""
        return self.request("G", _int_arg(pct, "gripper closure"))

    def set_speed(self, servo: int, dps: float) -> Reply:
        """Rate limit of servo 1, 2 (joints) or 3 (gripper), deg/s."""
        if servo not in P.SERVOS:
            raise ValueError(f"servo must be 1, 2 or 3, got {servo!r}")
        return self.request("S", servo, _int_arg(dps, "speed"))

    def set_watchdog(self, ms: int) -> Reply:
        """Hold position after ``ms`` of host silence; 0 disables the watchdog."""
        return self.request("W", _int_arg(ms, "watchdog timeout"))

    def stop(self) -> Reply:
        """Every servo holds where it is now."""
        return self.request("X")

    def version(self) -> tuple[int, int]:
        r = self.request("V")
        if len(r.values) != 2:
            raise ArmProtocolError(f"not a version reply: {r.line!r}")
        return r.values[0], r.values[1]

    def state(self) -> ArmState:
        return ArmState.from_reply(self.request("Q"))
