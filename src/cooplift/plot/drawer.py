"""A run's figures drawn in a second process while this one writes the trajectory.

Importing matplotlib takes about a second and drawing a run's figures 1-3 s more. A
:class:`Drawer` starts its process before the simulation: the process imports the plotting
code while this one compiles or runs the core, then draws the figures while this one writes
the trajectory and the summary. For a command with a core to spare (``cooplift run``); the
experiments of ``cooplift reproduce --jobs N`` keep every core busy and draw their own.

The process is ``python -m cooplift.plot.drawer``, in a session of its own (Ctrl-C at the
terminal reaches this process alone, which stops it), given its work and returning its
result as pickles on its standard input and output. Not a multiprocessing worker: one would
import the calling script again, and a script that calls the command's function without a
``__main__`` guard would run twice.

Nothing here imports matplotlib: this process never needs it. A process starts one drawer
at most: a later run in it (tests and scripts call the command's function again and again)
draws its own figures, as does one that has the plotting code imported already; a new process
would first have to import what this one has (:func:`beside`).
"""

from __future__ import annotations

import pickle
import subprocess
import sys
import threading
from contextlib import nullcontext
from pathlib import Path

from ..atomic import remove_partial, sigint_held


def draw(traj, numbers, out_dir, formats=("png",)) -> list[Path]:
    """Save those of the figures ``numbers`` that are drawn from a trajectory (plot.FIGURES;
    a scenario may list others, such as a sweep's) into ``out_dir``."""
    from . import FIGURES, save_figures  # noqa: PLC0415

    return save_figures(traj, [f for f in numbers if f in FIGURES], out_dir, formats)


_started = []   # not empty once this process has started a drawer


def beside():
    """A :class:`Drawer` as a context for the first run of a process; for a later one, or
    where this process has imported the plotting code already, a context giving None."""
    if _started or f"{__package__}.figures" in sys.modules:
        return nullcontext()
    _started.append(True)
    return Drawer()


class Drawer:
    """The second process, as a context: on leaving it the process ends; by an exception
    (Ctrl-C too) it is stopped at once and the file it was writing, if any, deleted."""

    def __init__(self):
        self._proc = subprocess.Popen([sys.executable, "-m", __name__], stdin=subprocess.PIPE,
                                      stdout=subprocess.PIPE, start_new_session=True)
        self._sender = self._out_dir = None

    def start(self, traj, numbers, out_dir, formats=("png",)) -> None:
        """Begin drawing, in the other process, what :func:`draw` would. The work is sent
        by a thread: the pipe takes it only as fast as the process reads it, once it has
        imported matplotlib."""
        self._out_dir = out_dir
        work = pickle.dumps((traj, list(numbers), Path(out_dir), tuple(formats)))
        self._sender = threading.Thread(target=self._send, args=(work,), daemon=True)
        self._sender.start()

    def _send(self, work: bytes) -> None:
        try:
            self._proc.stdin.write(work)
            self._proc.stdin.close()
        except (BrokenPipeError, ValueError):   # it ended: wait() reports how
            pass

    def wait(self) -> list[Path]:
        """The files the other process wrote; its exception, if it raised one."""
        self._sender.join()
        reply = self._proc.stdout.read()
        if self._proc.wait() != 0 or not reply:
            raise RuntimeError(f"the figure process ended with code {self._proc.returncode}")
        ok, value = pickle.loads(reply)
        if not ok:
            raise value
        return value

    def __enter__(self) -> Drawer:
        return self

    def __exit__(self, kind, *_) -> None:
        if kind is not None:
            with sigint_held():   # a second Ctrl-C does not cut the cleanup short
                self._proc.kill()   # it may stop in the middle of a file
                self._proc.wait()
                if self._out_dir is not None:
                    remove_partial(self._out_dir)
        for pipe in (self._proc.stdin, self._proc.stdout):
            try:
                pipe.close()
            except (BrokenPipeError, ValueError):   # closed already
                pass
        self._proc.wait()


def _serve() -> None:
    """The other process: import the plotting code, read the work, draw, reply."""
    from . import figures  # noqa: F401, PLC0415

    try:
        traj, numbers, out_dir, formats = pickle.load(sys.stdin.buffer)
    except EOFError:   # closed without work: a run that ended before its figures
        return
    try:
        reply = (True, draw(traj, numbers, out_dir, formats))
    except Exception as e:  # noqa: BLE001 (any error belongs to the caller)
        reply = (False, e)
    sys.stdout.buffer.write(pickle.dumps(reply))


if __name__ == "__main__":
    _serve()
