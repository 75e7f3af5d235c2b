"""Fuzzing the scenario loader and the CLI (issue 9): random and mutated scenario documents are
accepted (and then assemble into compiled parameters) or rejected with one line naming a
field; nothing raises an unhandled exception and a rejected run writes no file."""

import copy
import importlib.util
import re
from pathlib import Path

import numpy as np
import pytest
import tomli_w
import tomllib
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from typer.testing import CliRunner

import cooplift as cl
from cooplift.cli import app
from cooplift.assembly import build, state_layout, structure
from cooplift.loading import read_document
from cooplift.schema import Simulation, ScenarioError

SEEDS = ["thesis/3.2.2", "thesis/4.2.5", "thesis/3.2.3", "thesis/6.4.2", "robustness/thrust-loss",
         "robustness/turbulence", "robustness/noise", "robustness/link-drop",
         "robustness/differentiator", "robustness/limits"]
DOCS = {name: read_document(name)[0] for name in SEEDS}
# "file: field.path: rule": the path is dotted names, indices or quoted keys, or "scenario"
_KEY = r'([\w-]+|"(\\.|[^"\\\n])*")'   # a plain name or a JSON-quoted string
MESSAGE = re.compile(rf"^s\.toml: {_KEY}(\.{_KEY})*: \S")

scalars = st.one_of(
    st.integers(-10**6, 10**6), st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([0, 1, 2, -1, 0.0, 1e-300, 1e300, 3, 8, "linear", "pd", "consensus",
                     "levant", "thrust_loss", "link_drop", "detach", "exact", ""]),
    st.text(max_size=8), st.booleans())
values = st.recursive(scalars, lambda inner: st.one_of(
    st.lists(inner, max_size=4), st.dictionaries(st.text(max_size=6), inner, max_size=3)),
    max_leaves=8)
BLOCKS = {"wind": st.fixed_dictionaries({}, optional={
              "mean": st.lists(st.floats(-20, 20), min_size=0, max_size=4),
              "gust": st.fixed_dictionaries({"amplitude": st.lists(st.floats(-20, 20),
                                                                   min_size=3, max_size=3)},
                                            optional={"start": st.floats(-1, 40),
                                                      "duration": st.floats(-1, 5)}),
              "turbulence": st.fixed_dictionaries({}, optional={
                  "rate": st.floats(-10, 1e9), "airspeed": st.floats(-1, 30)}),
              "drag": st.floats(-1, 1)}),
          "sensing": st.fixed_dictionaries({}, optional={
              "rate": st.floats(-10, 1e9), "velocity_noise": st.floats(-1, 1),
              "differentiator": st.fixed_dictionaries({}, optional={
                  "use": st.sampled_from(["exact", "levant", "magic"]),
                  "lipschitz": st.floats(-1, 1e6)})}),
          "limits": st.fixed_dictionaries({}, optional={
              "max_thrust": st.floats(-5, 50), "max_tilt": st.floats(-1, 3)}),
          "faults": st.lists(st.fixed_dictionaries(
              {"kind": st.sampled_from(["thrust_loss", "link_drop", "detach", "boom"]),
               "time": st.floats(-1, 40)},
              optional={"agent": st.integers(-1, 5), "fraction": st.floats(-0.5, 1.5),
                        "link": st.lists(st.integers(0, 4), min_size=0, max_size=3)}),
              max_size=3)}


def _paths(doc, prefix=()):
    """Every (path, value) of a nested document."""
    if isinstance(doc, dict):
        items = doc.items()
    elif isinstance(doc, list):
        items = enumerate(doc)
    else:
        return
    for k, v in items:
        yield prefix + (k,), v
        yield from _paths(v, prefix + (k,))


def _set(doc, path, value):
    for k in path[:-1]:
        doc = doc[k]
    doc[path[-1]] = value


def _delete(doc, path):
    for k in path[:-1]:
        doc = doc[k]
    del doc[path[-1]]


@st.composite
def documents(draw):
    """A built-in scenario, changed by a few random mutations: a value replaced by a random
    one, a key deleted, an unknown key added, or a robustness block inserted."""
    doc = copy.deepcopy(DOCS[draw(st.sampled_from(SEEDS))])
    for _ in range(draw(st.integers(1, 4))):
        paths = list(_paths(doc))
        op = draw(st.sampled_from(["replace", "delete", "add", "block"]))
        if op == "block":
            key = draw(st.sampled_from(sorted(BLOCKS)))
            doc[key] = draw(BLOCKS[key])
        elif op == "add" or not paths:
            doc[draw(st.text(min_size=1, max_size=6))] = draw(values)
        else:
            path, _ = draw(st.sampled_from(paths))
            if op == "delete" and isinstance(path[-1], str):
                _delete(doc, path)
            else:
                _set(doc, path, draw(values))
    return doc


def _accepted(doc) -> bool:
    try:
        cl.from_dict(doc, "s.toml")
        return True
    except ScenarioError:
        return False


def _check(doc):
    """Accepted and assembled, or rejected with one line naming a field."""
    try:
        sc = cl.from_dict(doc, "s.toml")
    except ScenarioError as e:
        msg = str(e)
        assert "\n" not in msg and MESSAGE.match(msg), msg
        return False
    p, y0 = build(sc)   # valid input must assemble without error
    assert y0.size == state_layout(sc).size and np.all(np.isfinite(y0))
    return True


@settings(max_examples=800, deadline=None, suppress_health_check=list(HealthCheck))
@given(documents())
def test_mutated_documents_are_accepted_or_rejected_with_one_line(doc):
    _check(doc)


@settings(max_examples=500, deadline=None, suppress_health_check=list(HealthCheck))
@given(st.dictionaries(st.sampled_from(["simulation", "payload", "contact", "control", "attitude",
                                        "agents", "wind", "sensing", "limits", "faults", "x"]),
                       values, max_size=5))
def test_random_documents_are_rejected_with_one_line(doc):
    assert not _check(doc)   # no random document holds a valid team of agents


@settings(max_examples=300, deadline=None, suppress_health_check=list(HealthCheck))
@given(documents())
def test_cli_rejects_bad_documents_with_one_line_and_writes_nothing(tmp_path_factory, doc):
    """Through `cooplift run` (in process): exit 2, one line on stderr, no output directory.
    Accepted documents are filtered out (each would simulate up to its t_final); hypothesis
    fails the test as unsatisfiable if too few rejected ones are left to reach the CLI."""
    assume(not _accepted(doc))
    try:
        text = tomli_w.dumps(doc)
    except TypeError:   # a value or key TOML cannot write (e.g. None); the strategies draw none
        assume(False)
    try:   # the text must stand for a rejected document too (or not parse at all)
        assume(not _accepted(tomllib.loads(text)))
    except tomllib.TOMLDecodeError:
        pass
    tmp = tmp_path_factory.mktemp("fuzz")
    f = tmp / "s.toml"
    f.write_text(text)
    r = CliRunner().invoke(app, ["run", str(f), "--out", str(tmp / "out")])
    assert r.exit_code == 2, r.output
    lines = [ln for ln in r.output.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("error: "), r.output
    assert not (tmp / "out").exists()


@pytest.mark.parametrize("doc", [{"agents": []}, {"agents": [{}]}, {}])
def test_empty_documents_name_the_missing_field(doc):
    with pytest.raises(ScenarioError, match=r"^s\.toml: agents"):
        cl.from_dict(doc, "s.toml")


@pytest.mark.filterwarnings("error::RuntimeWarning")
@pytest.mark.parametrize("extreme", [1e300, -1e300, 1e-300])
def test_extreme_numbers_anywhere_are_accepted_or_rejected_without_numpy_warnings(extreme):
    """Every number of every seed document set to an extreme finite value in turn: one line or
    an assembled run, never an overflow warning or a traceback (the random drawing found
    |attachment| overflowing and a turbulence airspeed of 1e300 dividing by zero)."""
    rejected = 0
    for name in SEEDS:
        for path, v in list(_paths(DOCS[name])):
            if isinstance(v, (int, float)) and not isinstance(v, bool):
                doc = copy.deepcopy(DOCS[name])
                _set(doc, path, extreme)
                rejected += not _check(doc)
    assert rejected > 0   # the bounds are checked, not skipped


@pytest.mark.parametrize("extreme", [1e300, 1e-300])
def test_extreme_simulation_settings_run_or_are_rejected(extreme):
    """Each number of [simulation] (every field the schema has) set in turn to an extreme value
    in the seed documents: the document is rejected with one line naming the field, or a short
    run completes, or it stops with a one-line reason (dt = 1e-300 was accepted and overflowed
    an integer in simulate); nothing raises."""
    numeric = [k for k, f in Simulation.model_fields.items() if f.annotation in (float, int)
               or k in ("t_final", "dt", "output_dt", "rtol", "atol", "gravity", "max_speed",
                        "seed")]
    outcomes = {"rejected": 0, "completed": 0, "failed": 0}
    for name in SEEDS:
        for key in numeric:
            doc = copy.deepcopy(DOCS[name])
            sim = doc.setdefault("simulation", {})
            sim["t_final"], sim["output_dt"] = 0.05, 0.01   # a short run
            sim[key] = extreme
            try:
                sc = cl.from_dict(doc, "s.toml")
            except ScenarioError as e:
                assert "\n" not in str(e) and MESSAGE.match(str(e)), e
                outcomes["rejected"] += 1
                continue
            traj = cl.simulate(sc)
            status = traj.meta["status"]
            assert traj.ok or (status["message"] and "\n" not in status["message"]), status
            assert np.all(np.isfinite(traj.states))
            outcomes["completed" if traj.ok else "failed"] += 1
    # the bounds are checked (dt = 1e-300, t_final = 1e300, ...) and runs are made (rtol, a
    # huge seed, ... change nothing a fixed-step run uses)
    assert outcomes["rejected"] > 0 and outcomes["completed"] > 0, outcomes


def test_a_sample_of_the_fuzz_benchmark_finds_no_bug(tmp_path):
    """200 documents of benchmarks/fuzz_scenarios.py (the benchmark runs 10,000) through
    `cooplift run` in process: each refused with one line, completed with finite signals or
    stopped with a reason. The sample compiles no structure beyond the shipped ones: no
    mutation switches a choice, and a document whose deletions or extends chain make a new
    structure (24 kernels in a fresh process, 17 s each, before this) is not run."""
    spec = importlib.util.spec_from_file_location(
        "fuzz_scenarios", Path(__file__).parents[1] / "benchmarks" / "fuzz_scenarios.py")
    fz = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(fz)
    shipped = {structure(cl.load_scenario(name)) for name in cl.builtin_names()}
    counts, bugs = fz.fuzz(200, seed=18, root=tmp_path,
                           kinds=[k for k in fz.KINDS if k != "choice"], structures=shipped)
    assert not bugs, [(what, detail) for _, _, what, detail in bugs[:3]]
    assert counts["refused"] >= 100 and counts["completed"] >= 20, counts
