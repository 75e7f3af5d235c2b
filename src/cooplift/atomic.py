"""Files written under a temporary name and renamed into place when complete, so that a reader
never sees half a file; the cleanup of what an interrupted writer leaves behind; Ctrl-C held
over work it cannot cut cleanly, and worker processes that leave it to their parent."""

from __future__ import annotations

import os
import signal
import threading
from contextlib import contextmanager
from pathlib import Path


@contextmanager
def atomic_path(path):
    """Yield the temporary ``.<stem>.part<suffix>`` beside ``path`` to write; rename it to
    ``path`` on success, delete it on any exception (Ctrl-C too). The suffix stays last for
    writers that pick the format by it (Pillow)."""
    path = Path(path)
    tmp = path.with_name(f".{path.stem}.part{path.suffix}")
    try:
        yield tmp
        os.replace(tmp, path)
    except Exception as e:
        # A writer's own cleanup can fail on a Ctrl-C and raise in its place (zipfile, closing
        # the member np.savez was writing, raises ValueError): report the Ctrl-C, which the
        # CLI answers with exit 130.
        interrupt = _interrupt_behind(e)
        if interrupt is not None:
            raise interrupt from e
        raise
    finally:
        tmp.unlink(missing_ok=True)


@contextmanager
def sigint_held(children: bool = False):
    """Hold Ctrl-C (SIGINT) over the block: one that arrives there is raised (by the handler
    that was in place) at the end of the block, not in its middle; for work a Ctrl-C cannot
    cut cleanly (np.savez's zipfile, cut mid-member, raises from its cleanup and leaves an
    archive whose finalizer prints a traceback later). With ``children``, SIGINT is blocked
    too, so that the processes started in the block inherit it blocked. A no-op outside the
    main thread, where Python handles no signal."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    came = []
    old = signal.signal(signal.SIGINT, lambda *_: came.append(True))
    blocked = children and hasattr(signal, "pthread_sigmask")
    if blocked:
        signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
    try:
        yield
    finally:
        if blocked:   # a pending SIGINT is delivered now, to the recording handler
            signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})
        signal.signal(signal.SIGINT, old)   # runs the pending handlers first
        if came and callable(old):
            old(signal.SIGINT, None)


def worker_pool(jobs: int):
    """A pool of ``jobs`` spawned processes that leave Ctrl-C to this one: they ignore SIGINT
    and start with it blocked, so that a Ctrl-C while they start reaches none of them (spawn,
    not fork: the caller may run a progress thread, and numba its own)."""
    import multiprocessing  # noqa: PLC0415
    from multiprocessing import resource_tracker  # noqa: PLC0415

    resource_tracker.ensure_running()   # it unblocks SIGINT here when it starts
    with sigint_held(children=True):
        return multiprocessing.get_context("spawn").Pool(
            jobs, initializer=signal.signal, initargs=(signal.SIGINT, signal.SIG_IGN))


def _interrupt_behind(e: BaseException):
    """The KeyboardInterrupt that ``e`` was raised while handling, if any."""
    while e is not None:
        if isinstance(e, KeyboardInterrupt):
            return e
        e = e.__context__
    return None


def remove_partial(directory) -> None:
    """Delete the temporaries of atomic_path under ``directory``, at any depth: those of a
    process killed mid-write, which had no chance to delete its own."""
    for part in Path(directory).rglob(".*.part*"):   # the names atomic_path gives
        part.unlink()
