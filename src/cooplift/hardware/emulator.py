"""The real firmware in simavr, its UART on a pseudo-terminal.

    with EmulatedArm() as port:          # builds the firmware and the bridge if needed
        with ArmClient(port) as arm:
            arm.set_pose(10, 20)

The ATmega328P runs at 16 MHz in real time (tools/simavr_uart); the host talks to the
compiled firmware/arm_servo binary exactly as to a Nano on /dev/ttyUSB0.
"""

from __future__ import annotations

import shutil
import subprocess
import tempfile
import time
from pathlib import Path

from .errors import ArmError

MCU = "atmega328p"
F_CPU = 16_000_000

# What building and emulating needs, and the Debian package that brings it.
_NEEDS = {
    "make": "make",
    "cc": "gcc",
    "avr-gcc": "gcc-avr",
    "avr-size": "binutils-avr",
    "/usr/lib/avr/include/avr/io.h": "avr-libc",
    "/usr/share/arduino/Arduino.mk": "arduino-mk",
    "/usr/share/arduino/hardware/arduino/avr/cores/arduino/Arduino.h": "arduino-core-avr",
    "/usr/include/simavr/sim_avr.h": "libsimavr-dev",
}

_built: set[Path] = set()  # repositories built by this process (make runs once)


class EmulatorError(ArmError):
    """The firmware or the bridge did not build, or the emulator did not start."""


def repo_root() -> Path:
    """The source tree holding firmware/ and tools/ (this package is installed editable)."""
    root = Path(__file__).resolve().parents[3]
    if not (root / "firmware" / "arm_servo" / "Makefile").is_file():
        raise EmulatorError(
            f"no firmware/arm_servo under {root}: the emulator needs a source checkout "
            "of cooplift (pip install -e .), or pass root=..."
        )
    return root


def toolchain_missing() -> str | None:
    """Why the firmware cannot be built and emulated here, or None if it can."""
    missing = sorted(
        {pkg for need, pkg in _NEEDS.items()
         if not (Path(need).exists() if need.startswith("/") else shutil.which(need))}
    )
    if missing:
        return f"missing Debian packages {', '.join(missing)}: run firmware/install-deps.sh as root"
    return None


def _make(directory: Path) -> str:
    try:
        proc = subprocess.run(["make", "-C", str(directory)], capture_output=True, text=True,
                              timeout=600)
    except (OSError, subprocess.TimeoutExpired) as e:
        raise EmulatorError(f"make -C {directory} failed to run: {e}") from e
    out = proc.stdout + proc.stderr
    if proc.returncode != 0:
        tail = "\n".join(out.splitlines()[-25:])
        raise EmulatorError(f"make -C {directory} failed ({proc.returncode}):\n{tail}")
    return out


def build(root: Path | None = None, force: bool = False) -> tuple[Path, Path]:
    """Builds firmware and bridge (make decides what is stale); returns (elf, bridge)."""
    root = Path(root) if root is not None else repo_root()
    elf = root / "firmware" / "arm_servo" / "build" / "arm_servo.elf"
    bridge = root / "tools" / "simavr_uart" / "build" / "simavr_uart"
    if force or root not in _built:
        if (reason := toolchain_missing()) is not None:
            raise EmulatorError(reason)
        _make(root / "firmware" / "arm_servo")
        _make(root / "tools" / "simavr_uart")
        _built.add(root)
    return elf, bridge


class EmulatedArm:
    """Context manager running the firmware in simavr; ``with`` yields the pty path.

    pulses=True records every servo pulse the firmware generates (see
    :meth:`pulse_widths`). The emulator's own output goes to :attr:`log_path`.
    """

    def __init__(self, root: Path | None = None, *, pulses: bool = False,
                 start_timeout: float = 10.0):
        self.root = root
        self.pulses = pulses
        self.start_timeout = start_timeout
        self.port: str | None = None
        self.log_path: Path | None = None
        self.pulse_path: Path | None = None
        self.crashed: str | None = None  # the log, if the emulator died on its own
        self._proc: subprocess.Popen | None = None
        self._dir: Path | None = None

    def start(self) -> str:
        if self._proc is not None:
            raise EmulatorError("the emulator is already running")
        elf, bridge = build(self.root)
        self._dir = Path(tempfile.mkdtemp(prefix="cooplift-arm-"))
        link = self._dir / "uart0"
        self.log_path = self._dir / "simavr.log"
        cmd = [str(bridge), "-m", MCU, "-f", str(F_CPU), "-l", str(link)]
        if self.pulses:
            self.pulse_path = self._dir / "pulses.txt"
            cmd += ["-p", str(self.pulse_path)]
        with open(self.log_path, "wb") as log:
            self._proc = subprocess.Popen(cmd + [str(elf)], stdin=subprocess.DEVNULL,
                                          stdout=log, stderr=subprocess.STDOUT)
        deadline = time.monotonic() + self.start_timeout
        while not link.exists():
            if self._proc.poll() is not None or time.monotonic() > deadline:
                log_text = self.log()
                self.stop()
                raise EmulatorError(f"simavr did not start:\n{log_text}")
            time.sleep(0.01)
        self.port = str(link)
        return self.port

    def stop(self) -> None:
        """Stops the emulator (SIGTERM, then SIGKILL) and removes its files."""
        proc, self._proc = self._proc, None
        if proc is not None and proc.poll() is not None and proc.returncode != 0:
            self.crashed = self.log()
        if proc is not None and proc.poll() is None:
            proc.terminate()
            try:
                proc.wait(timeout=3)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
        if self._dir is not None:
            shutil.rmtree(self._dir, ignore_errors=True)
            self._dir = None
        self.port = self.pulse_path = None

    @property
    def running(self) -> bool:
        return self._proc is not None and self._proc.poll() is None

    def log(self) -> str:
        try:
            return self.log_path.read_text(errors="replace") if self.log_path else ""
        except OSError:
            return ""

    def pulse_widths(self) -> dict[int, list[tuple[float, float]]]:
        """Servo pulses so far: PORTB bit -> [(start, width)] in emulated microseconds."""
        if self.pulse_path is None:
            raise EmulatorError("start the emulator with pulses=True to record pulses")
        out: dict[int, list[tuple[float, float]]] = {}
        rows = self.pulse_path.read_text().split("\n")[:-1]  # the last may be half written
        for row in rows:
            t_us, bit, width_us = row.split()
            out.setdefault(int(bit), []).append((float(t_us), float(width_us)))
        return out

    def __enter__(self) -> str:
        return self.start()

    def __exit__(self, exc_type, exc, tb) -> None:
        self.stop()
        if self.crashed is not None and exc_type is None:
            raise EmulatorError(f"the emulator died while in use:\n{self.crashed}")
