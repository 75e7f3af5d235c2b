"""Latency and throughput of the arm's serial link, through the emulated firmware.

    python benchmarks/bench_hardware.py                 # table of latencies and burst time
    python benchmarks/bench_hardware.py --figure docs/img/hardware-follow.png
    python benchmarks/bench_hardware.py --figure docs/img/hardware-follow-6.4.3.png \
        --run RUN_DIR --agent 1         # RUN_DIR from `cooplift run examples/6.4.3-elbow`

Each latency is one command written to the pty until its reply line is read: the host
client, the pty, the simavr bridge, 115200-baud UART timing both ways and the
firmware's parsing. --figure also runs software in the loop on a synthetic run (joint 1
pushed past the servo's 90 deg, a 150 deg/s rate limit) and saves the comparison plot.
"""

from __future__ import annotations

import argparse
import shutil
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from cooplift.hardware import ArmClient
from cooplift.hardware.emulator import EmulatedArm
from cooplift.hardware.follow import follow


def latencies(arm: ArmClient, n: int, command: str, *args: int) -> list[float]:
    out = []
    for _ in range(n):
        t0 = time.perf_counter()
        arm.request(command, *args)
        out.append(time.perf_counter() - t0)
    return out


def percentile(xs: list[float], q: float) -> float:
    return float(np.percentile(xs, q))


def synthetic_run(run_dir: Path, duration: float = 6.0) -> Path:
    """One agent; joint 1 swings past +90 deg and back, joint 2 steps then oscillates."""
    run_dir.mkdir(parents=True, exist_ok=True)
    t = np.arange(0.0, duration + 1e-9, 0.005)
    q1 = np.radians(110.0) * np.sin(2 * np.pi * t / duration)
    q2 = np.where(t < 1.0, 0.0, np.radians(-40.0))
    q2 += np.radians(15.0) * np.sin(2 * np.pi * 1.5 * t) * (t > 3)
    q = np.stack([q1, q2], axis=-1)[:, None, :]
    np.savez(run_dir / "trajectory.npz", t=t, joint_angles=q)
    return run_dir


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("-n", type=int, default=500, help="commands per latency row")
    ap.add_argument("--figure", type=Path, help="also save the software-in-the-loop figure here")
    ap.add_argument("--run", type=Path, help="follow this run directory instead of the synthetic run")
    ap.add_argument("--agent", type=int, default=0, help="agent of --run to follow (0-based)")
    a = ap.parse_args()

    rows = []
    with EmulatedArm() as port, ArmClient(port, timeout=1.0) as arm:
        arm.set_watchdog(0)
        for label, cmd, args in (("Q (state)", "Q", ()), ("J (set joint)", "J", (1, 450)),
                                 ("V (version)", "V", ())):
            lat = latencies(arm, a.n, cmd, *args)
            rows.append((label, statistics.median(lat), percentile(lat, 99), max(lat)))
        commands = [("J", (1 + i % 2, (i * 7) % 1801 - 900)) for i in range(1000)]
        t0 = time.perf_counter()
        replies = arm.pipeline(commands)
        burst = time.perf_counter() - t0
        assert len(replies) == 1000

    print(f"command-to-reply latency through simavr, {a.n} commands each")
    print(f"{'command':16} {'median ms':>10} {'p99 ms':>8} {'max ms':>8}")
    for label, med, p99, mx in rows:
        print(f"{label:16} {med * 1e3:10.2f} {p99 * 1e3:8.2f} {mx * 1e3:8.2f}")
    print(f"burst: 1000 pipelined J commands in {burst:.2f} s ({1000 / burst:.0f} commands/s)")

    if a.figure is not None:
        tmp = Path(tempfile.mkdtemp(prefix="cooplift-sil-"))
        try:
            if a.run is None:
                run_dir, agent, speed = synthetic_run(tmp / "run"), 0, 150
            else:
                run_dir, agent, speed = a.run, a.agent, None
            with EmulatedArm() as port:
                res = follow(run_dir, port, agent=agent, rate=50, speed_dps=speed, out_dir=tmp)
            a.figure.parent.mkdir(parents=True, exist_ok=True)
            shutil.copyfile(res.figure_path, a.figure)
            print(f"software in the loop: {res.samples} samples at 50 Hz, RMS reported - "
                  f"commanded {res.rms_error_deg[0]:.1f} / {res.rms_error_deg[1]:.1f} deg, "
                  f"{res.clamped_samples} clamped, worst lateness {res.max_late_s * 1e3:.1f} ms"
                  f" -> {a.figure}")
        finally:
            shutil.rmtree(tmp, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
