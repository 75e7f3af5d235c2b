"""``cooplift arm``: talk to the arm's servo controller (a Nano, or the emulated firmware).

The port is a serial device (/dev/ttyUSB0), a pty from ``cooplift arm emulate``, or a
pyserial URL (``armref://`` is the pure-Python reference device). It can also come from
the environment variable COOPLIFT_ARM_PORT.
"""

from __future__ import annotations

import signal
import sys
import time
from pathlib import Path
from typing import Annotated, Optional

import typer
from rich.console import Console
from rich.table import Table

from .client import ArmClient, ArmState
from .errors import ArmCommandError, ArmError
from .protocol import Reply

arm_app = typer.Typer(
    help="Talk to the aerial manipulator's servo controller (protocol v1).",
    no_args_is_help=True,
)
_out = Console()
_err = Console(stderr=True)

Port = Annotated[str, typer.Option("--port", "-p", envvar="COOPLIFT_ARM_PORT",
                                   help="Serial device, pty or pyserial URL (armref://).")]
Timeout = Annotated[float, typer.Option("--timeout", help="Seconds to wait for each reply.")]
Wait = Annotated[bool, typer.Option(
    "--wait", help="Keep polling until the servos reach the target (feeds the watchdog).")]
# Negative angles must not be taken for options.
_NUMERIC = {"ignore_unknown_options": True}


def _fail(e: Exception) -> typer.Exit:
    _err.print(f"[red]error:[/red] {e}")
    return typer.Exit(2 if isinstance(e, ValueError) else 1)


def _run(port: str, timeout: float, action):
    try:
        with ArmClient(port, timeout=timeout) as arm:
            return action(arm)
    except (ArmError, ValueError) as e:
        raise _fail(e) from None


def _show(reply: Reply) -> None:
    note = "  [yellow](clamped to the servo's limits)[/yellow]" if reply.clamped else ""
    _out.print(f"{reply.line}{note}", highlight=False)


def _move(arm: ArmClient, reply: Reply, wait: bool) -> None:
    """Shows the reply; with wait, polls until the move ends (a one-shot command that
    exits at once goes silent, and the watchdog would then stop a slow move halfway)."""
    _show(reply)
    deadline = time.monotonic() + 60
    while wait and arm.state().moving:
        if time.monotonic() > deadline:
            raise ArmError("still moving after 60 s")
        time.sleep(0.05)


@arm_app.command()
def send(line: Annotated[str, typer.Argument(help='One command, e.g. "J 1 450".')],
         port: Port, timeout: Timeout = 0.5) -> None:
    """Send one raw protocol command and print the reply."""
    def act(arm: ArmClient) -> None:
        try:
            _show(arm.send_line(line))
        except ArmCommandError as e:
            _out.print(e.reply.line, highlight=False)
            raise typer.Exit(1) from None
    _run(port, timeout, act)


@arm_app.command(context_settings=_NUMERIC)
def joint(joint: Annotated[int, typer.Argument(help="1 or 2.")],
          deg: Annotated[float, typer.Argument(help="Target angle, degrees.")],
          port: Port, wait: Wait = False, timeout: Timeout = 0.5) -> None:
    """Set one joint's target angle."""
    _run(port, timeout, lambda arm: _move(arm, arm.set_joint(joint, deg), wait))


@arm_app.command(context_settings=_NUMERIC)
def pose(q1: Annotated[float, typer.Argument(help="Joint 1, degrees.")],
         q2: Annotated[float, typer.Argument(help="Joint 2, degrees.")],
         port: Port, wait: Wait = False, timeout: Timeout = 0.5) -> None:
    """Set both joints' target angles at once."""
    _run(port, timeout, lambda arm: _move(arm, arm.set_pose(q1, q2), wait))


@arm_app.command(context_settings=_NUMERIC)
def gripper(pct: Annotated[float, typer.Argument(help="0 open .. 100 closed.")],
            port: Port, wait: Wait = False, timeout: Timeout = 0.5) -> None:
    """Set the gripper's closure."""
    _run(port, timeout, lambda arm: _move(arm, arm.set_gripper(pct), wait))


@arm_app.command(context_settings=_NUMERIC)
def speed(servo: Annotated[int, typer.Argument(help="1, 2 (joints) or 3 (gripper).")],
          dps: Annotated[float, typer.Argument(help="Rate limit, deg/s (1..375).")],
          port: Port, timeout: Timeout = 0.5) -> None:
    """Set one servo's rate limit."""
    _run(port, timeout, lambda arm: _show(arm.set_speed(servo, dps)))


@arm_app.command(context_settings=_NUMERIC)
def watchdog(ms: Annotated[int, typer.Argument(help="Timeout in ms (50..60000), 0 = off.")],
             port: Port, timeout: Timeout = 0.5) -> None:
    """Set the watchdog: hold position after this much host silence."""
    _run(port, timeout, lambda arm: _show(arm.set_watchdog(ms)))


@arm_app.command()
def stop(port: Port, timeout: Timeout = 0.5) -> None:
    """Hold every servo where it is now."""
    _run(port, timeout, lambda arm: _show(arm.stop()))


@arm_app.command()
def version(port: Port, timeout: Timeout = 0.5) -> None:
    """Print the device's protocol version."""
    _run(port, timeout, lambda arm: _out.print("protocol %d.%d" % arm.version()))


def _state_table(st: ArmState) -> Table:
    table = Table("", "position", "target")
    table.add_row("joint 1, deg", f"{st.joints_deg[0]:.1f}", f"{st.target_deg[0]:.1f}")
    table.add_row("joint 2, deg", f"{st.joints_deg[1]:.1f}", f"{st.target_deg[1]:.1f}")
    table.add_row("gripper, %", str(st.gripper_pct), str(st.target_gripper_pct))
    flags = [n for n, on in (("moving", st.moving), ("watchdog tripped", st.watchdog_tripped),
                             ("stopped", st.stopped)) if on]
    table.caption = ", ".join(flags) or "idle"
    return table


@arm_app.command()
def state(port: Port, timeout: Timeout = 0.5) -> None:
    """Query positions, targets and flags once."""
    _run(port, timeout, lambda arm: _out.print(_state_table(arm.state())))


@arm_app.command()
def stream(port: Port,
           rate: Annotated[float, typer.Option(help="Queries per second.",
                                               min=0.1, max=100)] = 10.0,
           duration: Annotated[float, typer.Option(help="Seconds; 0 = until Ctrl-C.", min=0)] = 0.0,
           timeout: Timeout = 0.5) -> None:
    """Print the state as CSV lines at a fixed rate."""
    def act(arm: ArmClient) -> None:
        print("t_s,q1_deg,q2_deg,gripper_pct,flags", flush=True)
        start = time.monotonic()
        k = 0
        try:
            while duration == 0 or k / rate <= duration:
                while (wait := start + k / rate - time.monotonic()) > 0:
                    time.sleep(wait)
                st = arm.state()
                print(f"{time.monotonic() - start:.3f},{st.joints_deg[0]:.1f},"
                      f"{st.joints_deg[1]:.1f},{st.gripper_pct},{st.flags}", flush=True)
                k += 1
        except KeyboardInterrupt:
            pass
    _run(port, timeout, act)


@arm_app.command()
def follow(run_dir: Annotated[Path, typer.Argument(help="Run directory with trajectory.npz.")],
           port: Port,
           agent: Annotated[int, typer.Option(help="Which agent's arm (0-based).", min=0)] = 0,
           rate: Annotated[float, typer.Option(help="Commands per second.", min=1, max=200)] = 50.0,
           out: Annotated[Optional[Path], typer.Option(
               help="Output folder (default RUN_DIR).")] = None,
           speed_dps: Annotated[Optional[float], typer.Option(
               "--speed", help="Set both joints' rate limit first, deg/s.")] = None,
           timeout: Timeout = 0.5) -> None:
    """Stream a run's joint angles to the device and log what it reports (CSV + figure)."""
    from .follow import follow as run_follow

    try:
        res = run_follow(run_dir, port, agent=agent, rate=rate, out_dir=out,
                         speed_dps=speed_dps)
    except (ArmError, ValueError) as e:
        raise _fail(e) from None
    _out.print(f"{res.samples} samples; RMS reported - commanded: "
               f"{res.rms_error_deg[0]:.2f} deg, {res.rms_error_deg[1]:.2f} deg; "
               f"{res.clamped_samples} clamped; worst lateness {res.max_late_s * 1e3:.1f} ms")
    _out.print(f"wrote {res.csv_path} and {res.figure_path}", highlight=False)


@arm_app.command()
def emulate(pulses: Annotated[bool, typer.Option(
        help="Also record servo pulses.")] = False) -> None:
    """Run the firmware in simavr and print its pty until Ctrl-C."""
    from .emulator import EmulatedArm

    # SIGTERM too should stop the emulator and remove its files.
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(0))
    try:
        emu = EmulatedArm(pulses=pulses)
        with emu as port:
            _out.print(f"emulated arm on {port}  (Ctrl-C stops it)", highlight=False)
            if pulses:
                _out.print(f"servo pulses (t_us bit width_us) in {emu.pulse_path}",
                           highlight=False)
            try:
                while True:
                    time.sleep(1)
            except KeyboardInterrupt:
                pass
    except ArmError as e:
        raise _fail(e) from None
