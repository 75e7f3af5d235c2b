"""The command line: outputs of a run, and one-line errors (exit 2, no files) for bad input."""

import json
import re

import numpy as np
import pytest

import cooplift as cl
from cooplift.assembly import build
from cooplift.params import agent_param

from _support import TWO_AGENTS, cooplift

GOOD = TWO_AGENTS   # a valid scenario file, 0.5 s


def test_run_writes_trajectory_summary_and_figures(tmp_path):
    out = tmp_path / "out"
    r = cooplift("run", "thesis/3.2.2", "--out", str(out))
    assert r.returncode == 0, r.stderr
    s = json.loads((out / "summary.json").read_text())
    assert s["scenario"] == "thesis/3.2.2"
    assert {"final", "claims", "timing"} <= set(s)
    sim = cl.load_scenario("thesis/3.2.2").simulation
    assert {"wall_s", "compile_s", "steps"} <= set(s["timing"])
    assert s["timing"]["steps"] == round(sim.t_final / sim.dt)
    assert all(c["passed"] for c in s["claims"]) and len(s["claims"]) >= 10
    assert set(s["claims"][0]) >= {"name", "expected", "measured", "tolerance", "passed"}
    assert s["final"]["thrust"][0] == pytest.approx(14.85, abs=0.01)
    assert sorted(p.name for p in out.glob("fig-*.png")) == [f"fig-3.{k}.png" for k in range(1, 7)]
    assert (out / "trajectory.npz").stat().st_size > 0


BAD = [
    ("unknown key", GOOD.replace("t_final = 0.5", "t_final = 0.5\ntfinal = 3"),
     "simulation.tfinal: unknown key"),
    ("negative mass", GOOD.replace("[simulation]", "[payload]\nmass = -1.5\n[simulation]"),
     "payload.mass: Input should be greater than 0"),
    ("negative spring", GOOD.replace("[simulation]", "[contact]\nstiffness = -5\n[simulation]"),
     "contact.stiffness: Input should be greater than 0"),
    ("non-symmetric Gamma", GOOD.replace("[simulation]",
     "[control]\nGamma = [[10, 1, 0], [0, 10, 0], [0, 0, 10]]\n[simulation]"),
     "control.Gamma: must be symmetric"),
    ("indefinite Gamma", GOOD.replace("[simulation]", "[control]\nGamma = [10, -1, 10]\n[simulation]"),
     "control.Gamma: must be positive definite"),
    ("squeeze does not sum to zero", GOOD.replace("[0.0, -2.0, 0.0]", "[0.0, -1.0, 0.0]"),
     "agents.squeeze: x and y components must sum to zero"),
    ("zero attachment", GOOD.replace("[0.0, 0.15, 0.0]", "[0.0, 0.0, 0.0]"),
     "agents.1.attachment: must not have zero length"),
    ("malformed TOML", GOOD.replace("t_final = 0.5", "t_final = = 0.5"), "malformed TOML"),
    ("vanishing step", GOOD.replace("t_final = 0.5", "t_final = 0.5\ndt = 1e-300"),
     "simulation: t_final / dt = 5e+299 steps exceed 1e+09"),
    ("too many rows", GOOD.replace("t_final = 0.5", "t_final = 2e4\ndt = 1e-3\noutput_dt = 1e-3"),
     "simulation: t_final / output_dt = 2e+07 logged rows exceed 1e+06"),
]


@pytest.mark.parametrize("what,text,message", BAD, ids=[b[0] for b in BAD])
def test_bad_input_gets_one_line_naming_the_field(tmp_path, what, text, message):
    f = tmp_path / "s.toml"
    f.write_text(text)
    out = tmp_path / "out"
    r = cooplift("run", str(f), "--out", str(out))
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and message in lines[0], r.stderr
    assert "Traceback" not in r.stderr
    assert not out.exists()


def test_good_file_runs(tmp_path):
    f = tmp_path / "s.toml"
    f.write_text(GOOD)
    r = cooplift("run", str(f), "--out", str(tmp_path / "o"))
    assert r.returncode == 0, r.stderr
    assert json.loads((tmp_path / "o" / "summary.json").read_text())["scenario"] == "mini"


def test_numerical_failure_exits_1_and_keeps_the_trajectory(tmp_path):
    f = tmp_path / "s.toml"
    f.write_text(GOOD.replace("t_final = 0.5", "t_final = 0.5\nmax_speed = 0.01"))
    r = cooplift("run", str(f), "--out", str(tmp_path / "o"))
    assert r.returncode == 1 and "run stopped at t =" in r.stderr
    assert (tmp_path / "o" / "trajectory.npz").exists()


def test_list_names_the_thesis_scenarios():
    r = cooplift("list")
    assert r.returncode == 0 and "thesis/3.2.2" in r.stdout


def test_defaults_are_validated_like_given_values(tmp_path):
    """The default Gamma (3 diagonal entries) becomes the 3x3 matrix the core indexes."""
    f = tmp_path / "s.toml"
    f.write_text(GOOD)
    p, _ = build(cl.load_scenario(f))
    Gamma = agent_param(p, "Gamma")
    assert Gamma.shape == (2, 3, 3) and (Gamma == 10 * np.eye(3)).all()


def test_overrides_change_only_the_copy():
    """apply_overrides copies the containers along each path and leaves its input as it was."""
    import copy  # noqa: PLC0415
    from cooplift.loading import apply_overrides, read_document  # noqa: PLC0415

    doc, _ = read_document("thesis/4.2.5")
    before = copy.deepcopy(doc)
    out = apply_overrides(doc, {"agents[*].mass": 0.9, "agents[1].mass_estimate": 0.7,
                                "simulation.dt": 0.004, "wind.mean": [1.0, 0.0, 0.0]})
    assert doc == before
    assert [a["mass"] for a in out["agents"]] == [0.9, 0.9, 0.9]
    assert out["agents"][1]["mass_estimate"] == 0.7 and out["simulation"]["dt"] == 0.004
    assert out["wind"]["mean"] == [1.0, 0.0, 0.0] and out["payload"] == doc["payload"]
    sc = cl.variant(cl.load_scenario("thesis/4.2.5"), {"agents[*].mass": 0.9})
    assert [a.mass for a in sc.agents] == [0.9, 0.9, 0.9]
    for path, what in (("simulation.t_final.x", "'t_final' is not a table"),
                       ("agents[0].attachment.x", "'attachment' is not a table"),
                       ("name[0].x", "'name' is not a list")):
        with pytest.raises(cl.ScenarioError, match=f"override {re.escape(path)}: {what}"):
            apply_overrides(doc, {path: 1.0})
