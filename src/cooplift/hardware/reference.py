"""Pure-Python reference of the arm firmware: the same protocol, limits and rate limiter.

It serves unit tests and demos without the AVR toolchain (through the ``armref://``
URL, see :mod:`cooplift.hardware.urlhandler.protocol_armref`). The firmware running in
the emulator is the implementation of record: the protocol tests run against both and
so keep the two in step. Not modelled: the UART's finite buffers and baud-rate timing.
"""

from __future__ import annotations

import math
import time
from typing import Callable

from . import protocol as P
from .protocol import ErrorCode

# Per servo: travel limits in centidegrees (as the firmware's SPEC table).
_LIMITS = ((-9000, 9000), (-9000, 9000), (0, 9000))


def _clamp(v: int, lo: int, hi: int) -> int:
    return lo if v < lo else hi if v > hi else v


def _parse_int(s: str, i: int) -> tuple[int, int] | None:
    """An optionally signed integer at s[i:] -> (value saturated at ARG_MAX, end)."""
    j = i
    neg = False
    if j < len(s) and s[j] in "+-":
        neg = s[j] == "-"
        j += 1
    k = j
    while k < len(s) and s[k].isdigit() and s[k].isascii():
        k += 1
    if k == j:
        return None
    v = min(int(s[j:k]), P.ARG_MAX)
    return (-v if neg else v), k


def _to_ddeg(cdeg: int) -> int:
    """Centidegrees -> decidegrees, half away from zero (as the firmware)."""
    return (cdeg + 5) // 10 if cdeg >= 0 else -((5 - cdeg) // 10)


class ReferenceArm:
    """The device, fed bytes with :meth:`feed` and drained with :meth:`read`.

    ``clock`` returns seconds; the servo frames (every 20 ms from creation) and the
    watchdog are evaluated lazily against it whenever the device is touched.
    """

    def __init__(self, clock: Callable[[], float] = time.monotonic):
        self._clock = clock
        self._t0 = clock()
        self._frames_done = 0
        self.pos = [0, 0, 0]  # centidegrees
        self.tgt = [0, 0, 0]
        self.step = [2 * P.RATE_DEFAULT_DPS] * 3  # centidegrees per frame
        self.flags = 0
        self.wdt_ms = P.WDT_DEFAULT_MS
        self.wdt_armed = False
        self.last_cmd = self._t0
        self._line = bytearray()
        self._long = self._lost = False
        self._out = bytearray(b"! BOOT %d %d\n" % P.PROTOCOL_VERSION)

    # ------------------------------------------------------------------ time

    def _run_frames(self, upto: int) -> None:
        n = upto - self._frames_done
        if n <= 0:
            return
        for i in range(3):
            d = self.tgt[i] - self.pos[i]
            self.pos[i] += int(math.copysign(min(abs(d), n * self.step[i]), d))
        self._frames_done = upto

    def advance(self) -> None:
        """Runs the servo frames and the watchdog up to the clock's present."""
        now = self._clock()
        if self.wdt_armed and self.wdt_ms:
            trip = self.last_cmd + self.wdt_ms / 1000
            if trip <= now:
                self._run_frames(math.floor((trip - self._t0) / P.FRAME_S))
                self._hold()
                self.flags |= P.FLAG_WDT
                self._out += b"! WDT\n"
        self._run_frames(math.floor((now - self._t0) / P.FRAME_S))

    def _hold(self) -> None:
        self.tgt = list(self.pos)
        self.wdt_armed = False

    # ------------------------------------------------------------------ bytes

    def feed(self, data: bytes) -> None:
        self.advance()
        for b in data:
            if b == 0x0A:
                self._execute()
                self._line.clear()
                self._long = self._lost = False
            elif b == 0x0D:
                pass
            elif b == 0 or b >= 0x80:
                self._lost = True
            elif len(self._line) < P.LINE_MAX:
                self._line.append(b)
            else:
                self._long = True

    def read(self) -> bytes:
        self.advance()
        out = bytes(self._out)
        self._out.clear()
        return out

    # ------------------------------------------------------------------ protocol

    def _reply(self, text: str, tag: int | None) -> None:
        self._out += (text + (f" #{tag}" if tag is not None else "") + "\n").encode()

    def _err(self, code: ErrorCode, tag: int | None = None) -> None:
        self._reply(f"ERR {int(code)} {code.name}", tag)

    def _execute(self) -> None:
        if self._lost:
            return self._err(ErrorCode.LOST)
        if self._long:
            return self._err(ErrorCode.LONG)
        line = self._line.decode("ascii")
        if not line:
            return
        tag = None
        if "#" in line:
            h = line.index("#")
            parsed = _parse_int(line, h + 1)
            if (not line[h + 1:h + 2].isdigit() or parsed is None or parsed[1] != len(line)
                    or parsed[0] > P.TAG_MAX):
                return self._err(ErrorCode.SYNTAX)
            tag = parsed[0]
            line = line[:h]
        if not line:
            return self._err(ErrorCode.UNKNOWN, tag)
        cmd = line[0].upper()  # the line is ASCII: only a-z change
        if cmd not in P.COMMANDS:
            return self._err(ErrorCode.UNKNOWN, tag)
        args: list[int] = []
        i = 1
        while True:
            while i < len(line) and line[i] in " ,\t":
                i += 1
            if i == len(line):
                break
            parsed = _parse_int(line, i)
            if parsed is None or (parsed[1] < len(line) and line[parsed[1]] not in " ,\t"):
                return self._err(ErrorCode.SYNTAX, tag)
            if len(args) == 3:
                return self._err(ErrorCode.ARGS, tag)
            args.append(parsed[0])
            i = parsed[1]
        if len(args) != P.COMMANDS[cmd]:
            return self._err(ErrorCode.ARGS, tag)

        clamped = False
        if cmd == "J":
            if args[0] not in P.JOINTS:
                return self._err(ErrorCode.INDEX, tag)
            j = args[0] - 1
            clamped = self._set_target(j, args[1] * 10)
            vals = [args[0], self.tgt[j] // 10]
        elif cmd == "P":
            clamped = self._set_target(0, args[0] * 10)
            clamped |= self._set_target(1, args[1] * 10)
            vals = [self.tgt[0] // 10, self.tgt[1] // 10]
        elif cmd == "G":
            pct = _clamp(args[0], 0, P.GRIPPER_MAX_PCT)
            clamped = pct != args[0]
            self.tgt[2] = pct * 90
            vals = [pct]
        elif cmd == "S":
            if args[0] not in P.SERVOS:
                return self._err(ErrorCode.INDEX, tag)
            dps = _clamp(args[1], P.RATE_MIN_DPS, P.RATE_MAX_DPS)
            clamped = dps != args[1]
            self.step[args[0] - 1] = 2 * dps
            vals = [args[0], dps]
        elif cmd == "W":
            ms = 0 if args[0] == 0 else _clamp(args[0], P.WDT_MIN_MS, P.WDT_MAX_MS)
            clamped = ms != args[0]
            self.wdt_ms = ms
            vals = [ms]
        elif cmd == "Q":
            moving = P.FLAG_MOVING if self.pos != self.tgt else 0
            vals = [_to_ddeg(self.pos[0]), _to_ddeg(self.pos[1]), (self.pos[2] + 45) // 90,
                    self.tgt[0] // 10, self.tgt[1] // 10, (self.tgt[2] + 45) // 90,
                    self.flags | moving]
        elif cmd == "V":
            vals = list(P.PROTOCOL_VERSION)
        else:  # X
            self._hold()
            self.flags = (self.flags & ~P.FLAG_WDT) | P.FLAG_STOPPED
            vals = []
        if cmd in "JPG":
            self.flags &= ~(P.FLAG_WDT | P.FLAG_STOPPED)
            self.wdt_armed = True
        self._reply(" ".join([("CL " if clamped else "OK ") + cmd, *map(str, vals)]), tag)
        self.last_cmd = self._clock()

    def _set_target(self, i: int, cdeg: int) -> bool:
        lo, hi = _LIMITS[i]
        self.tgt[i] = _clamp(cdeg, lo, hi)
        return self.tgt[i] != cdeg
