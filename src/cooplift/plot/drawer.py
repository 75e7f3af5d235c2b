"""A run's figures drawn in a second process while this one writes the trajectory.

Importing matplotlib takes about a second and drawing a run's figures 1-3 s more. A
:class:`Drawer` starts its process before the simulation: the process imports the plotting
code while this one compiles or runs the core, then draws the figures while this one writes
the trajectory and the summary. For a command with a core to spare (``cooplift run``); the
experiments of ``cooplift reproduce --jobs N`` keep every core busy and draw their own.

Nothing here imports matplotlib: this process never needs it.
"""

from __future__ import annotations

from pathlib import Path

from ..atomic import quiet_pool, remove_partial, sigint_held


def draw(traj, numbers, out_dir, formats=("png",)) -> list[Path]:
    """Save those of the figures ``numbers`` that are drawn from a trajectory (plot.FIGURES;
    a scenario may list others, such as a sweep's) into ``out_dir``."""
    from . import FIGURES, save_figures  # noqa: PLC0415

    return save_figures(traj, [f for f in numbers if f in FIGURES], out_dir, formats)


def _import_plotting() -> None:
    from . import figures  # noqa: F401, PLC0415


class Drawer:
    """The second process, as a context: on leaving it the process ends; by an exception
    (Ctrl-C too) it is stopped at once and the file it was writing, if any, deleted."""

    def __init__(self):
        self._pool = quiet_pool(1, _import_plotting)
        self._pending = self._out_dir = None

    def start(self, traj, numbers, out_dir, formats=("png",)) -> None:
        """Begin drawing, in the other process, what :func:`draw` would."""
        self._out_dir = out_dir
        self._pending = self._pool.apply_async(draw, (traj, numbers, out_dir, formats))

    def wait(self) -> list[Path]:
        """The files the other process wrote; its exception, if it raised one."""
        return self._pending.get()

    def __enter__(self) -> "Drawer":
        return self

    def __exit__(self, kind, *_) -> None:
        if kind is None:
            self._pool.close()
        else:
            with sigint_held():   # a second Ctrl-C does not cut the cleanup short
                self._pool.terminate()   # SIGTERM: it may stop in the middle of a file
                if self._out_dir is not None:
                    remove_partial(self._out_dir)
        self._pool.join()
