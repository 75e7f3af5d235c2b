"""Files renamed into place when complete (cooplift.atomic)."""

import os
import signal
import time

import pytest

from cooplift.atomic import atomic_path, sigint_held, remove_partial


def test_a_complete_write_is_renamed_into_place(tmp_path):
    with atomic_path(tmp_path / "trajectory.npz") as tmp:
        assert tmp == tmp_path / ".trajectory.part.npz"   # the suffix last, for Pillow
        tmp.write_text("done")
    assert [p.name for p in tmp_path.iterdir()] == ["trajectory.npz"]


def test_an_exception_leaves_neither_the_file_nor_a_partial(tmp_path):
    with pytest.raises(KeyboardInterrupt), atomic_path(tmp_path / "trajectory.npz") as tmp:
        tmp.write_text("half")
        raise KeyboardInterrupt
    assert not list(tmp_path.iterdir())


def test_a_writer_whose_cleanup_fails_on_ctrl_c_still_reports_the_interrupt(tmp_path):
    """np.savez interrupted mid-member: zipfile's close raises ValueError while handling the
    KeyboardInterrupt; the interrupt is what comes out (the CLI's exit 130), and no file."""
    with pytest.raises(KeyboardInterrupt), atomic_path(tmp_path / "trajectory.npz") as tmp:
        tmp.write_text("half")
        try:
            raise KeyboardInterrupt
        except KeyboardInterrupt:
            raise ValueError("Can't close the ZIP file while there is an open writing handle")
    assert not list(tmp_path.iterdir())


def test_remove_partial_removes_what_a_killed_writer_left_and_nothing_else(tmp_path):
    """What cooplift reproduce's Ctrl-C cleanup does for the workers it stops."""
    run = tmp_path / "3.2.2"
    run.mkdir()
    for name in (".trajectory.part.npz", ".fig-3.1.part.png", "fig-3.2.png", "summary.json"):
        (run / name).write_text("")
    remove_partial(tmp_path)
    assert sorted(p.name for p in run.iterdir()) == ["fig-3.2.png", "summary.json"]


def test_a_ctrl_c_inside_sigint_held_waits_for_the_block_then_interrupts(tmp_path):
    """The Ctrl-C arrives mid-block: the block runs to its end (here: the write completes and
    is renamed into place), then KeyboardInterrupt is raised and the handler is restored."""
    before = signal.signal(signal.SIGINT, signal.default_int_handler)
    path = tmp_path / "a.txt"
    try:
        with pytest.raises(KeyboardInterrupt), sigint_held(), atomic_path(path) as tmp:
            os.kill(os.getpid(), signal.SIGINT)
            time.sleep(0.05)   # Python runs the handler at the next bytecode: now deferred
            tmp.write_text("complete")
        assert path.read_text() == "complete"
        assert signal.getsignal(signal.SIGINT) is signal.default_int_handler
    finally:
        signal.signal(signal.SIGINT, before)
