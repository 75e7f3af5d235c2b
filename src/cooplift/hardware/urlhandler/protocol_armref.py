"""``armref://``: a pyserial port whose far end is the pure-Python reference arm.

    serial.serial_for_url("armref://")   # after importing cooplift.hardware

Replies are produced as soon as a command line is written; the servo frames and the
watchdog follow the wall clock (see :class:`cooplift.hardware.reference.ReferenceArm`).
"""

from __future__ import annotations

import time
import urllib.parse

from serial.serialutil import PortNotOpenError, SerialBase, SerialException, to_bytes

from ..reference import ReferenceArm


class Serial(SerialBase):
    def open(self) -> None:
        if self.is_open:
            raise SerialException("Port is already open.")
        if self._port is None:
            raise SerialException("Port must be configured before it can be used.")
        parts = urllib.parse.urlsplit(self._port)
        if parts.scheme != "armref" or parts.netloc or parts.path or parts.query:
            raise SerialException(f"expected the URL 'armref://', got {self._port!r}")
        self._arm = ReferenceArm()
        self._buf = bytearray()
        self.is_open = True
        self.reset_input_buffer()  # as a real port opens: the boot banner is gone

    def close(self) -> None:
        self.is_open = False
        super().close()

    def _reconfigure_port(self) -> None:
        pass  # nothing to configure

    def _pull(self) -> None:
        if not self.is_open:
            raise PortNotOpenError()
        self._buf += self._arm.read()

    @property
    def in_waiting(self) -> int:
        self._pull()
        return len(self._buf)

    def read(self, size: int = 1) -> bytes:
        deadline = None if self._timeout is None else time.monotonic() + self._timeout
        self._pull()
        while len(self._buf) < size and (deadline is None or time.monotonic() < deadline):
            time.sleep(0.001)  # the watchdog may still speak
            self._pull()
        data = bytes(self._buf[:size])
        del self._buf[:size]
        return data

    def write(self, data) -> int:
        if not self.is_open:
            raise PortNotOpenError()
        data = to_bytes(data)
        self._arm.feed(data)
        return len(data)

    def reset_input_buffer(self) -> None:
        self._pull()
        self._buf.clear()

    def reset_output_buffer(self) -> None:
        pass

    def _update_break_state(self) -> None:
        pass

    def _update_rts_state(self) -> None:
        pass

    def _update_dtr_state(self) -> None:
        pass

    @property
    def cts(self) -> bool:
        return True

    @property
    def dsr(self) -> bool:
        return True

    @property
    def ri(self) -> bool:
        return False

    @property
    def cd(self) -> bool:
        return True
