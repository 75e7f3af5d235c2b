"""The arm servo protocol, version 1.0: constants and line codecs.

The specification is docs/hardware-protocol.md; the firmware is
firmware/arm_servo/arm_servo.ino. The constants here must equal the firmware's (the
protocol tests check them against the emulated device).
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from enum import IntEnum
from typing import Sequence

from .errors import ArmProtocolError

PROTOCOL_VERSION = (1, 0)
BAUDRATE = 115200

LINE_MAX = 40  # characters of a command line, without the newline
RX_BUFFER = 128  # the device's receive ring, bytes
# The host keeps at most this many bytes of unanswered commands on the wire, so that
# the device's receive ring can never overflow (see "Flow control" in the spec).
MAX_IN_FLIGHT = 96
ARG_MAX = 999_999  # larger magnitudes saturate here on the device
TAG_MAX = 65_535

JOINTS = (1, 2)
SERVOS = (1, 2, 3)  # 3 is the gripper
JOINT_LIMIT_DDEG = 900  # +/- 90 deg, in 0.1 deg
GRIPPER_MAX_PCT = 100
RATE_MIN_DPS, RATE_MAX_DPS, RATE_DEFAULT_DPS = 1, 375, 180
WDT_MIN_MS, WDT_MAX_MS, WDT_DEFAULT_MS = 50, 60_000, 1000
FRAME_S = 0.020  # servo frame; the rate limiter steps once per frame

FLAG_MOVING, FLAG_WDT, FLAG_STOPPED = 1, 2, 4

# Command letter -> number of integer arguments.
COMMANDS = {"J": 2, "P": 2, "G": 1, "S": 2, "W": 1, "Q": 0, "V": 0, "X": 0}


class ErrorCode(IntEnum):
    """Codes of ``ERR <code> <NAME>`` replies."""

    UNKNOWN = 1  # no such command letter
    SYNTAX = 2  # an argument or the tag is not a decimal integer
    ARGS = 3  # wrong number of arguments
    INDEX = 4  # no such joint or servo
    LONG = 5  # line longer than LINE_MAX
    LOST = 6  # a byte of the line was lost or garbled on the way in


@dataclass(frozen=True)
class Reply:
    """One reply line: ``OK``/``CL`` (clamped) with values, or ``ERR`` with a code."""

    status: str  # "OK", "CL" or "ERR"
    command: str  # the command letter; "" for ERR
    values: tuple[int, ...] = ()
    tag: int | None = None
    error: ErrorCode | None = None
    line: str = ""

    @property
    def ok(self) -> bool:
        return self.status != "ERR"

    @property
    def clamped(self) -> bool:
        return self.status == "CL"


@dataclass(frozen=True)
class Event:
    """An unsolicited line from the device: ``! BOOT <major> <minor>`` or ``! WDT``."""

    name: str
    values: tuple[int, ...] = ()
    line: str = ""


_INT = r"[+-]?\d+"
_REPLY = re.compile(rf"^(OK|CL) ([A-Z])((?: {_INT})*)(?: #(\d+))?$")
_ERROR = re.compile(r"^ERR (\d+) ([A-Z]+)(?: #(\d+))?$")
_EVENT = re.compile(rf"^! ([A-Z]+)((?: {_INT})*)$")


def _tag(text: str | None) -> int | None:
    if text is None:
        return None
    tag = int(text)
    if tag > TAG_MAX:
        raise ArmProtocolError(f"reply tag {tag} out of range")
    return tag


def parse_line(raw: bytes | str) -> Reply | Event:
    """Parses one line from the device (without its newline).

    Raises :class:`ArmProtocolError` for anything the protocol does not allow.
    """
    if isinstance(raw, bytes):
        try:
            raw = raw.decode("ascii")
        except UnicodeDecodeError:
            raise ArmProtocolError(f"non-ASCII bytes from the device: {raw!r}") from None
    line = raw.rstrip("\r")
    if m := _REPLY.match(line):
        status, cmd, vals, tag = m.groups()
        if cmd not in COMMANDS:
            raise ArmProtocolError(f"reply for unknown command {cmd!r}: {line!r}")
        values = tuple(int(v) for v in vals.split())
        if any(abs(v) > ARG_MAX for v in values):   # the device sends nothing it cannot take
            raise ArmProtocolError(f"reply value beyond +/-{ARG_MAX}: {line!r}")
        return Reply(status, cmd, values, _tag(tag), None, line)
    if m := _ERROR.match(line):
        code, name, tag = m.groups()
        try:
            err = ErrorCode(int(code))
        except ValueError:
            raise ArmProtocolError(f"unknown error code in {line!r}") from None
        if err.name != name:
            raise ArmProtocolError(f"error code {code} named {name!r}, expected {err.name}")
        return Reply("ERR", "", (), _tag(tag), err, line)
    if m := _EVENT.match(line):
        name, vals = m.groups()
        return Event(name, tuple(int(v) for v in vals.split()), line)
    raise ArmProtocolError(f"unparseable line from the device: {line!r}")


def encode_command(command: str, args: Sequence[int] = (), tag: int | None = None) -> bytes:
    """One command line, newline included: ``J 1 450 #7\\n``.

    Raises ValueError for an unknown letter, a wrong argument count, a non-integer
    argument or one past ``ARG_MAX`` (the device would saturate it: a host bug).
    """
    if command not in COMMANDS:
        raise ValueError(f"unknown command {command!r}; known: {''.join(COMMANDS)}")
    if len(args) != COMMANDS[command]:
        raise ValueError(f"{command} takes {COMMANDS[command]} arguments, got {len(args)}")
    parts = [command]
    for a in args:
        if isinstance(a, bool) or not isinstance(a, int):
            raise ValueError(f"argument {a!r} of {command} is not an integer")
        if abs(a) > ARG_MAX:
            raise ValueError(f"argument {a} of {command} exceeds +/-{ARG_MAX}")
        parts.append(str(a))
    if tag is not None:
        if not 0 <= tag <= TAG_MAX:
            raise ValueError(f"tag {tag} outside 0..{TAG_MAX}")
        parts.append(f"#{tag}")
    line = " ".join(parts)
    assert len(line) <= LINE_MAX, line  # 2 arguments of 7 characters and a tag fit
    return line.encode("ascii") + b"\n"
