"""The figures of `cooplift run` are drawn in a second process (plot/drawer.py): the same
files, byte for byte, as drawn in the calling process, and its errors reach the caller."""

import pytest

import cooplift as cl
from cooplift.plot.drawer import Drawer, draw


@pytest.fixture(scope="module")
def short_run():
    sc = cl.variant(cl.load_scenario("thesis/3.2.2"), {"simulation.t_final": 1.0})
    return sc, cl.simulate(sc)


def test_figures_drawn_by_the_other_process_are_those_drawn_here(short_run, tmp_path):
    sc, traj = short_run
    here = draw(traj, sc.figures, tmp_path / "here")
    with Drawer() as drawer:
        drawer.start(traj, sc.figures, tmp_path / "there")
        there = drawer.wait()
    assert [p.name for p in there] == [p.name for p in here] == [
        f"fig-{n}.png" for n in sc.figures]
    for a, b in zip(here, there):
        assert a.read_bytes() == b.read_bytes(), a.name


def test_an_error_in_the_other_process_reaches_the_caller(short_run, tmp_path):
    sc, traj = short_run
    blocked = tmp_path / "a-file"
    blocked.write_text("")
    with Drawer() as drawer:
        drawer.start(traj, sc.figures, blocked)
        with pytest.raises(FileExistsError):
            drawer.wait()
