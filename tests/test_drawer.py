"""The figures of `cooplift run` are drawn in a second process (plot/drawer.py): the same
files, byte for byte, as drawn in the calling process; its errors reach the caller; a process
starts one at most."""

import subprocess
import sys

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


def test_only_a_first_run_without_the_plotting_code_imported_starts_a_drawer():
    code = ("import sys; from cooplift.plot.drawer import Drawer, beside; "
            "first, second = beside(), beside(); "
            "ok = isinstance(first, Drawer) and second.__enter__() is None "
            "and 'matplotlib' not in sys.modules; first.__exit__(None, None, None); "
            "sys.exit(0 if ok else 1)")
    assert subprocess.run([sys.executable, "-c", code], timeout=300, check=False).returncode == 0
    draw_here = "import cooplift.plot.figures; from cooplift.plot.drawer import beside; " \
                "import sys; sys.exit(0 if beside().__enter__() is None else 1)"
    assert subprocess.run([sys.executable, "-c", draw_here], timeout=300, check=False).returncode == 0


@pytest.mark.parametrize("name", ["thesis/3.2.2", "thesis/5.5.3-b-stable"])
def test_drawing_loads_no_compiled_code(name, tmp_path):
    """The drawing process needs matplotlib alone: a figure calling a compiled helper loaded
    numba into it, a second of a run's figures."""
    sc = cl.variant(cl.load_scenario(name), {"simulation.t_final": 1.0})
    cl.simulate(sc).save(tmp_path / "run.npz")
    code = ("import sys; from pathlib import Path; from cooplift.trajectory import Trajectory; "
            "from cooplift.plot.drawer import draw; "
            f"files = draw(Trajectory.load({str(tmp_path / 'run.npz')!r}), {sc.figures!r}, "
            f"Path({str(tmp_path)!r})); "
            f"sys.exit(len(files) != {len(sc.figures)} or 'numba' in sys.modules)")
    assert subprocess.run([sys.executable, "-c", code], timeout=300, check=False).returncode == 0
