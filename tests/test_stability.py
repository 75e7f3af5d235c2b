"""Stability regions: boundaries found by the scan, confirmed by runs from the equilibrium."""

import json

import numpy as np
import pytest

import cooplift as cl
from cooplift import linear, stability
from tests._support import cooplift


def confirm(sc, path, value, seed_value, duration=30.0):
    """Growth of a random perturbation (1e-4 in the reduced coordinates) of the equilibrium
    at ``path = value`` over ``duration``: d(end) / d(0), inf if the run fails."""
    cur = stability.parameter_value(sc, path)
    point = stability._Point(sc, [path], [cur], [(value, value)])
    point.seed([(seed_value,)])
    _, y, _ = point((value,))
    lin = linear.linearize(point.scenario((value,)), at=(sc.simulation.t_final, y),
                           inputs=False)
    direction = np.random.default_rng(1).standard_normal(lin.Q.shape[1])
    _, d = linear.perturbed_run(lin, duration, direction=direction)
    return d[-1] / d[0] if np.isfinite(d[-1]) else np.inf


@pytest.mark.parametrize("path, lo, hi, seed_value, expected", [
    # force law (5.17)-(5.19): Gamma_i of (5.18), stable above (docs/payload-attitude.md 0.0189)
    ("control.Gamma", 0.01, 0.05, 0.03, 0.01906),
    # moment law (5.16): k_Omega_c at Gamma = 0.01, stable below
    ("control.payload_attitude.k_Omega", 0.1, 3.0, 0.2, 0.4241),
])
def test_boundary_of_the_ch5_laws_is_confirmed_by_runs(path, lo, hi, seed_value, expected):
    sc = cl.load_scenario("thesis/5.5.3-b")      # the gains (5.56), Gamma = 0.01
    region = stability.stability_region(sc, path, lo, hi, points=9)
    assert len(region.boundaries) == 1
    b = region.boundaries[0]
    assert b == pytest.approx(expected, rel=2e-3)
    stable_above = region.intervals[0][1] == pytest.approx(hi)
    inside, outside = (b * 1.05, b * 0.95) if stable_above else (b * 0.95, b * 1.05)
    assert confirm(sc, path, inside, seed_value) < 0.1      # measured 2e-3 over 30 s
    assert confirm(sc, path, outside, seed_value) > 10.0    # grows (or the run fails)


@pytest.mark.parametrize("args, message", [
    (["--param", "control.nothing", "--range", "0:1"], "no parameter 'nothing'"),
    (["--param", "control.law", "--range", "0:1"], "is not numeric"),
    (["--param", "control.Gamma", "--range", "1:1"], "is empty"),
    (["--param", "control.Gamma", "--range", "2:1"], "is reversed"),
    (["--param", "control.Gamma", "--range", "-1:1"], "Gamma"),
])
def test_bad_input_is_one_line_and_writes_nothing(tmp_path, args, message):
    out = tmp_path / "out"
    r = cooplift("stability", "thesis/5.5.3-b", *args, "--out", out, timeout=300)
    assert r.returncode == 2, r.stderr
    assert message in r.stderr and len(r.stderr.strip().splitlines()) == 1, r.stderr
    assert not out.exists()


def test_cli_writes_the_interval_and_the_plot(tmp_path):
    r = cooplift("stability", "thesis/5.5.3-b", "--param", "control.payload_attitude.k_Omega",
                 "--range", "0.1:3", "--points", "7", "--out", tmp_path, timeout=600)
    assert r.returncode == 0, r.stderr
    data = json.loads((tmp_path / "stability.json").read_text())
    assert data["boundaries"][0] == pytest.approx(0.4241, rel=2e-3)
    assert data["stable_intervals"][0][0] == 0.1 and data["marked"] == [1.0]
    assert (tmp_path / "stability.png").stat().st_size > 1000


def test_a_map_on_two_processes_is_the_map_on_one():
    """Over Gamma x k_Omega on 5.5.3-b, rows scanned in forked workers from the first row's
    seed find the boundaries the serial scan finds (to the bisection's 1e-4), each on a row
    of the grid."""
    sc = cl.load_scenario("thesis/5.5.3-b")
    args = (sc, "control.Gamma", 0.005, 0.1, "control.payload_attitude.k_Omega", 0.2, 3.0)
    one, two = (stability.stability_region(*args, points=5, jobs=j) for j in (1, 2))
    assert len(one.boundaries) == len(two.boundaries) >= 2
    for (a, ka), (b, kb) in zip(one.boundaries, two.boundaries):
        assert ka == kb and b == pytest.approx(a, rel=2e-4)
    np.testing.assert_allclose(one.abscissa, two.abscissa, rtol=1e-6, atol=1e-9)
    assert {k for _, k in one.boundaries} <= set(one.grid[1].tolist())
