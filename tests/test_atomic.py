"""Files renamed into place when complete (cooplift.atomic)."""

import pytest

from cooplift.atomic import atomic_path, remove_partial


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
