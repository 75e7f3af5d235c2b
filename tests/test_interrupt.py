"""Ctrl-C (SIGINT) stops `cooplift run`, `reproduce` and `sweep` with exit code 130 and a one-line
message, and leaves no partial file: no temporary of cooplift.atomic (``.*.part*``), and every
file left is complete (it loads).

Each case starts the command in a process group of its own and signals it at a point found by
watching the output folder: while a temporary exists (a file is being written), or once the
first complete file of a kind is there. The whole group is signalled, as Ctrl-C at a terminal
does, except in one case that signals the parent alone (``kill -INT``)."""

import csv
import json
import os
import signal
import time

import numpy as np
import pyarrow.parquet as pq
import pytest
from PIL import Image

from cooplift.trajectory import Trajectory

from _support import cooplift

RUN = """
extends = "thesis/3.2.2"
[simulation]
t_final = 2.0
"""

SWEEP = """
name = "tiny"
base = "thesis/3.2.2"
batch_size = 1
overrides = { "simulation.t_final" = 0.5 }
[[parameters]]
path = "payload.mass"
grid = [1.0, 1.2, 1.4, 1.6]
"""


def writing(out):
    """A file is being written: a temporary of atomic_path exists."""
    return any(out.rglob(".*.part*"))


def present(pattern):
    def check(out):
        return any(out.glob(pattern))
    check.__name__ = f"present({pattern!r})"
    return check


def check_complete(path):
    """Raise unless ``path`` is a whole file of its kind."""
    kind = path.suffix
    if kind == ".npz":
        traj = Trajectory.load(path)
        assert traj.t.size and traj.states.shape[0] == traj.t.size
    elif kind in (".png", ".gif"):
        with Image.open(path) as im:
            for k in range(getattr(im, "n_frames", 1)):
                im.seek(k)
                im.load()   # a truncated file raises here
    elif kind == ".json":
        json.loads(path.read_text())
    elif kind == ".parquet":
        assert pq.read_table(path).num_rows > 0
    elif kind == ".html":
        assert path.read_text().endswith("</html>")
    elif kind == ".js":   # the plotly.js the experiments' viewers share
        from plotly.offline import get_plotlyjs
        assert path.read_text(encoding="utf-8") == get_plotlyjs()
    elif kind == ".csv":
        with open(path, newline="") as fh:
            rows = list(csv.reader(fh))
        assert len(rows) > 1 and len({len(r) for r in rows}) == 1
    else:
        raise AssertionError(f"{path}: a file of no known kind")


def interrupt(args, out, when, group=True, timeout=300):
    """Start ``cooplift ARGS``, send SIGINT once ``when(out)`` holds; the exit code, stderr
    and the seconds from the signal to the exit."""
    # SIGINT as a terminal leaves it, even when this test runs where it is ignored (started
    # in the background by a shell), which the command would inherit
    proc = cooplift(*args, background=True, start_new_session=True,
                    preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    deadline = time.monotonic() + timeout
    while not (out.exists() and when(out)):
        if proc.poll() is not None:
            pytest.fail(f"ended before {when.__name__}: {proc.communicate()}")
        assert time.monotonic() < deadline, f"no {when.__name__} in {timeout} s"
        time.sleep(0.002)
    sent = time.monotonic()
    if group:
        os.killpg(proc.pid, signal.SIGINT)
    else:
        proc.send_signal(signal.SIGINT)
    _, stderr = proc.communicate(timeout=120)
    return proc.returncode, stderr, time.monotonic() - sent


def assert_only_complete_files(out):
    left = sorted(p for p in out.rglob("*") if p.is_file())
    assert not list(out.rglob("*.part*")), left
    assert not [p for p in left if p.name.startswith(".")], left
    for path in left:
        check_complete(path)
    return left


CASES = {
    # name: (command after the output option, point, signal the whole group)
    "run-writing": (["run", "SCENARIO", "--csv"], writing, True),
    "run-after-trajectory": (["run", "SCENARIO", "--csv"], present("trajectory.npz"), True),
    # the figures are drawn by a second process (plot/drawer.py), which leaves Ctrl-C to
    # the command: signalled as a group, or the command alone
    "run-drawing": (["run", "SCENARIO"], lambda out: any(out.glob(".fig-*.part*")), True),
    "run-drawing-parent-only": (["run", "SCENARIO"], lambda out: any(out.glob(".fig-*.part*")),
                                False),
    "reproduce-j1-writing": (["reproduce", "--only", "3.2.2,4.1.3", "-j", "1"], writing, True),
    "reproduce-j2-writing": (["reproduce", "--only", "3.2.2,3.2.3", "-j", "2"], writing, True),
    "reproduce-j2-parent-only": (["reproduce", "--only", "3.2.2,3.2.3,4.1.3", "-j", "2"],
                                 present("*/trajectory.npz"), False),
    "sweep-after-a-batch": (["sweep", "SPEC"], present("batches/batch-*.parquet"), True),
    "sweep-writing-plots": (["sweep", "SPEC"], lambda out: any(out.glob("plots/.*.part*")),
                            True),
}


@pytest.mark.parametrize("case", CASES)
def test_interrupt_leaves_only_complete_files(case, tmp_path):
    args, when, group = CASES[case]
    (tmp_path / "run.toml").write_text(RUN)
    (tmp_path / "sweep.toml").write_text(SWEEP)
    args = [{"SCENARIO": tmp_path / "run.toml", "SPEC": tmp_path / "sweep.toml"}.get(a, a)
            for a in args]
    out = tmp_path / "out"
    code, stderr, delay = interrupt([*args, "--out", out], out, when, group)
    assert code == 130, stderr
    assert "interrupted" in stderr and "Traceback" not in stderr, stderr
    assert_only_complete_files(out)
    assert delay < 10   # stopped at once, not after the work still queued
    if args[0] == "reproduce":
        assert not (out / "report.html").exists()   # written last, after every experiment
        assert not (out / "4.1.3").exists()   # not started when Ctrl-C came: not run
    if args[0] == "sweep":
        assert "--resume" in stderr
        assert (out / "runs.parquet").exists() == (case == "sweep-writing-plots")
