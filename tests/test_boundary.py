"""Input checked at the boundary (issue 18): every number finite unless its field says
otherwise, setpoints that contradict what the law assumes refused (or run on request with a
warning), messages that point the right way, ``extends`` that replaces alternatives."""

import copy
import math
import re
import subprocess
import sys
import warnings

import numpy as np
import pytest
import tomli_w

import cooplift as cl
from cooplift.loading import apply_overrides, builtin_names, from_dict, read_document
from cooplift.schema import ScenarioError, ScenarioWarning, warnings_of

from _support import cooplift

NON_FINITE = (math.nan, math.inf, -math.inf)
INF_MEANS_NONE = {"stop", "max_speed"}   # schema.OrInf


def numeric_leaves(v, path=()):
    """Paths of the numbers (not booleans) of a document."""
    if isinstance(v, dict):
        for k, x in v.items():
            yield from numeric_leaves(x, path + (k,))
    elif isinstance(v, list):
        for j, x in enumerate(v):
            yield from numeric_leaves(x, path + (j,))
    elif isinstance(v, (int, float)) and not isinstance(v, bool):
        yield path


def replaced(doc, path, value):
    doc = copy.deepcopy(doc)
    t = doc
    for p in path[:-1]:
        t = t[p]
    t[path[-1]] = value
    return doc


def refusal(doc):
    """The one-line message with which ``doc`` is refused (no warning may be raised)."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(ScenarioError) as e:
            from_dict(doc, "s.toml")
    return str(e.value)


@pytest.mark.parametrize("name", builtin_names())
def test_every_number_of_every_shipped_scenario_must_be_finite(name):
    """Each numeric leaf set to NaN, inf and -inf in turn is refused with one line naming
    the field (every named key of the leaf's path, in order) and the rule. The fields where
    inf means "none" (a term's ``stop``, ``max_speed``) accept inf and refuse NaN."""
    doc, _ = read_document(name)
    paths = list(numeric_leaves(doc))
    assert len(paths) > 10
    for path in paths:
        for x in NON_FINITE:
            inf_is_none = path[-1] in INF_MEANS_NONE
            if inf_is_none and x == math.inf:
                from_dict(replaced(doc, path, x), "s.toml")
                continue
            msg = refusal(replaced(doc, path, x))
            rule = ("must be a number (inf: none), got nan" if inf_is_none and math.isnan(x)
                    else "" if inf_is_none else "finite")
            assert "\n" not in msg and rule in msg, (path, x, msg)
            where = msg.split(": ")[1]
            keys = [k for k in path if isinstance(k, str)]
            named = [k for k in where.split(".") if not k.isdigit()]
            # the leaf's own key in the path or, for a rule between fields, in the rule
            assert [k for k in named if k in keys] in (keys, keys[:-1]), (path, msg)
            assert keys[-1] in msg, (path, msg)


def test_validating_every_shipped_scenario_imports_no_compiled_code():
    """The schema validates in plain Python (docs/architecture.md): loading every built-in
    scenario, the start checks of dynamic manipulators, cables and vehicle sets included,
    leaves numba unimported in a fresh process (a dynamic manipulator's check compiled three
    model functions, 11 s on an empty cache)."""
    code = ("import sys, warnings; from cooplift.loading import builtin_names, load_scenario; "
            "warnings.simplefilter('ignore'); [load_scenario(n) for n in builtin_names()]; "
            "print(len(builtin_names())); sys.exit('numba' in sys.modules)")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=300, check=False)
    assert done.returncode == 0 and int(done.stdout) >= 41, done.stderr


def test_non_finite_matrices_say_not_finite_not_symmetric():
    doc, _ = read_document("thesis/4.2.5")
    lap = doc["control"]["estimation"]["graph"]["laplacian"]
    cases = {("control", "Gamma", 1): "control.Gamma: must be finite",
             ("control", "estimation", "graph", "laplacian", 0, 1):
                 "control.estimation.graph.laplacian.0.1: must be a finite number, got nan"}
    assert lap[0][1] == -1
    for path, message in cases.items():
        assert message in refusal(replaced(doc, path, math.nan))
    rigid, _ = read_document("thesis/5.5.3-a")
    bad = replaced(rigid, ("payload", "inertia", 0), math.nan)
    assert "payload.inertia: must be finite (I_c" in refusal(bad)


@pytest.mark.parametrize("override,message", [
    ({"payload.velocity": [math.inf, 0.0, 0.0]}, "payload.velocity.0: must be a finite number"),
    ({"simulation.gravity": math.inf}, "simulation.gravity: must be a finite number, got inf"),
    ({"attitude.loop": "ideal", "attitude.yaw": math.nan}, "attitude.yaw: must be a finite number"),
], ids=["infinite velocity", "infinite gravity", "NaN yaw, ideal loop"])
def test_cli_refuses_non_finite_input_with_exit_2_and_no_output(tmp_path, override, message):
    doc, _ = read_document("thesis/3.2.2")
    doc = apply_overrides(doc, override)
    f = tmp_path / "s.toml"
    f.write_text(tomli_w.dumps(doc))   # nan and inf as TOML writes them
    out = tmp_path / "out"
    r = cooplift("run", f, "--out", out)
    assert r.returncode == 2, r.stderr
    assert r.stderr.strip().splitlines() == [r.stderr.strip()] and message in r.stderr, r.stderr
    assert "Warning" not in r.stderr + r.stdout and not out.exists()


# Each rule of the setpoints, the scenario that breaks it and its message.
SHAPE = "control.setpoint_shape"
RIGID_MOMENT = {"agents[0].squeeze": [0.0, 1.0, 0.0], "agents[1].squeeze": [0.0, -1.0, 0.0],
                "agents[2].squeeze": []}
SETPOINT_RULES = [
    ("thesis/3.2.2", {SHAPE: {"value": [0.5, 0.0, 0.0], "law": "ramp"}},
     "control.setpoint_shape: the known-mass law needs sum_i f_z^d = M_c g (3.2), a shape s(t) "
     "that settles at 1; it settles at 0.5"),
    ("thesis/3.2.2", {SHAPE: [0.0, 0.0, 0.0]}, "settles at 1; it settles at 0"),
    ("thesis/3.2.3", {SHAPE: {"value": [1.0, 0.0, 0.0], "law": "sin", "omega": 1.0}},
     "settles at 1; it oscillates or grows without end"),
    ("thesis/4.2.5", {SHAPE: {"value": [1.0, 0.0, 0.0], "law": "decay"}},
     "with an estimated mass f_z^d = s(t) M_hat_i g (4.3) carries the payload only if s(t) "
     "settles at a positive value; it settles at 0"),
    ("thesis/4.2.5", {"agents[0].squeeze": [2.0, 0.0, 1.0], "agents[1].squeeze": [-1.0, 0.0,
                                                                                   -0.5],
                      "agents[2].squeeze": [-1.0, 0.0, -0.5]},
     "agents.squeeze: the z components must be 0: the force law gives each agent its lift "
     "f_z^d = s(t) M_hat_i g (4.3); found 1 N"),
    ("thesis/3.2.2", {"agents[0].squeeze": [0.0, 3.0, 0.0]},
     "agents.squeeze: x and y components must sum to zero over the agents at all times (3.3), "
     "largest sum 3 N"),
    ("thesis/5.5.3-a", RIGID_MOMENT,
     "agents.squeeze: squeeze forces on a rigid payload must be internal (no net force or "
     "moment, Lambda s = 0 (5.21)); found a net force up to 0 N and moment up to"),
    ("thesis/5.5.3-a", {"agents[0].squeeze": [0.0, 0.0, 1.0], "agents[1].squeeze": [],
                        "agents[2].squeeze": []}, "found a net force up to 1 N"),
]


@pytest.mark.parametrize("base,override,message", SETPOINT_RULES,
                         ids=[f"{b}-{m[:40]}" for b, _, m in SETPOINT_RULES])
def test_setpoints_the_law_cannot_meet_are_refused_unless_allowed(base, override, message):
    doc = apply_overrides(read_document(base)[0], override)
    msg = refusal(doc)
    assert message in msg and "control.allow_unbalanced_setpoints = true" in msg, msg
    sc = from_dict(apply_overrides(doc, {"control.allow_unbalanced_setpoints": True}))
    rule = msg.split(": ", 1)[1].split(" (control.allow_unbalanced")[0]
    assert rule in warnings_of(sc)


def test_an_allowed_unbalanced_setpoint_runs_and_says_so():
    """The known-mass law with s -> 0.5: the run's warnings carry the rule, and the payload,
    carried by half its weight, sinks: -Gamma_z (v_z - 0) + ... balances M_c g / 2 at
    v_z = -M_c g / (2 sum Gamma_z) (each agent's force law (3.1) absorbs its share)."""
    sc = cl.variant(cl.load_scenario("thesis/3.2.2"),
                    {SHAPE: [0.5, 0.0, 0.0], "control.allow_unbalanced_setpoints": True,
                     "control.velocity": [0.0, 0.0, 0.0], "simulation.t_final": 10.0})
    with pytest.warns(ScenarioWarning, match="settles at 0.5"):
        tr = cl.simulate(sc)
    assert any("settles at 0.5" in w for w in tr.meta["warnings"])
    Gz = len(sc.agents) * sc.control.Gamma[2][2]
    expected = -sc.payload.mass * sc.simulation.gravity / (2 * Gz)
    assert tr["v_c"][-1, 2] == pytest.approx(expected, rel=1e-3)


def test_shape_components_and_rigid_shape_are_refused():
    doc = read_document("thesis/3.2.2")[0]
    assert "the others are unused and must be 0" in refusal(
        apply_overrides(doc, {SHAPE: [1.0, 0.0, 1.0]}))
    rigid = read_document("thesis/5.5.3-a")[0]
    assert "law = 'attitude' sets f^d by (5.21)" in refusal(
        apply_overrides(rigid, {SHAPE: {"value": [1.0, 0.0, 0.0], "law": "ramp"}}))
    from_dict(apply_overrides(rigid, {SHAPE: [1.0, 0.0, 0.0]}))   # the default, restated


def test_no_contact_law_carries_nothing_and_checks_no_setpoint():
    sc = cl.load_scenario("examples/inverted-recovery")
    assert sc.contact.law == "none" and sc.setpoint_findings() == []


# Tables whose keys exclude each other: a child's choice replaces the parent's, in a file
# that extends another and in an override.
PARENTS = {"parent-qvd": 'extends = "thesis/5.5.3-a"\n[control.payload_attitude]\n'
                         "q_v_d = [0.0, 0.0, 0.2]\n",
           "parent-power": 'extends = "thesis/3.2.2"\n[contact]\nlaw = "power"\nexponent = 2.5\n'}
ADJACENCY = [[0.0, 1.0, 1.0], [1.0, 0.0, 0.0], [1.0, 0.0, 0.0]]
ALTERNATIVES = [
    ("thesis/4.2.5", "control.estimation.graph", {"edges": [[1, 2], [2, 3]]},
     {"laplacian": None}),
    ("thesis/4.2.5", "control.estimation.graph", {"adjacency": ADJACENCY}, {"laplacian": None}),
    ("parent-qvd", "control.payload_attitude", {"axis": [0.0, 0.0, 1.0], "angle": 0.5},
     {"q_v_d": None}),
    ("parent-power", "contact", {"law": "cubic"}, {"exponent": None}),
]


@pytest.mark.parametrize("base,table,choice,dropped", ALTERNATIVES,
                         ids=["edges over laplacian", "adjacency over laplacian",
                              "axis and angle over q_v_d", "contact law drops the exponent"])
def test_extends_and_overrides_replace_alternatives(tmp_path, base, table, choice, dropped):
    if base in PARENTS:
        (tmp_path / "parent.toml").write_text(PARENTS[base])
        base = str(tmp_path / "parent.toml")
    parent = cl.load_scenario(base)
    part = lambda sc: eval(f"sc.{table}")   # noqa: E731 (the table, by its dotted path)
    assert all(getattr(part(parent), k) is not None for k in dropped)
    f = tmp_path / "child.toml"
    f.write_text(f'extends = "{base}"\n[{table}]\n' + tomli_w.dumps(choice))
    for sc in (cl.load_scenario(f),
               cl.variant(parent, {f"{table}.{k}": v for k, v in choice.items()})):
        assert {k: getattr(part(sc), k) for k in choice} == choice
        assert {k: getattr(part(sc), k) for k in dropped} == dropped


@pytest.mark.parametrize("claim,message", [
    ({"signal": "sin"}, "claims.0.signal: no signal 'sin'"),
    ({"signal": "R"}, "claims.0.signal: 'R' is a matrix per agent"),
    ({"signal": "v_c", "agent": 1}, "claims.0.agent: 'v_c' is a team signal"),
    ({"signal": "v", "component": 3}, "claims.0.component: 'v' has 3 component(s), got 3"),
], ids=["unknown signal", "matrix", "team signal per agent", "component"])
def test_claims_name_a_signal_and_a_number_of_it(claim, message):
    doc = read_document("thesis/3.2.2")[0]
    doc["claims"] = [{"name": "c", "tolerance": 1.0, **claim}]
    assert message in refusal(doc)


def test_a_signal_that_overflows_from_a_finite_state_stops_the_run():
    """A spring of 1e-300 N/m: the state stays finite, the Lyapunov value V (spring energy
    f^2 / 2k) overflows. The run is reported failed at the first such row, naming the
    signal, and keeps the rows before it (found by benchmarks/fuzz_scenarios.py)."""
    sc = cl.variant(cl.load_scenario("robustness/limits"),
                    {"contact.stiffness": 1e-300, "simulation.t_final": 1.0})
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)
        tr = cl.simulate(sc)
    st = tr.meta["status"]
    assert not tr.ok and st["code"] == cl.status.NONFINITE and st["signal"] == "V", st
    assert "the logged signal V became non-finite" in st["message"]
    assert tr.t[-1] < st["time"] and np.all(np.isfinite(tr["V"]))


def test_the_step_warning_of_a_huge_mode_names_a_step_and_raises_no_numpy_warning():
    """A mass estimate of 1e300 kg: the initial state's modes are ~1e101 1/s; the bound on dt
    is found on a log scale (a linear bisection from dt reported 0 s) and |R| = inf prints
    no warning (found by benchmarks/fuzz_scenarios.py)."""
    sc = cl.variant(cl.load_scenario("robustness/gust"),
                    {"agents[0].mass_estimate": 1e300, "simulation.t_final": 0.1})
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        tr = cl.simulate(sc)
    assert not tr.ok
    assert not [w for w in caught if issubclass(w.category, RuntimeWarning)]
    step = [str(w.message) for w in caught if "simulation.dt" in str(w.message)]
    assert step, [str(w.message) for w in caught]
    bound = float(re.search(r"dt <= (\S+) s", step[0]).group(1))
    assert 0.0 < bound < 1e-90


@pytest.mark.parametrize("parameter,message", [
    ('grid = [1.0, nan]', "parameters.0.grid.1: must hold finite numbers, got nan"),
    ('grid = { start = 1.0, stop = inf, num = 3 }', "parameters.0.grid.stop: must be a finite"),
    ('distribution = "uniform"\nlow = 1.0\nhigh = inf', "parameters.0.high: must be a finite "
     "number, got inf"),
    ('distribution = "normal"\nmean = nan\nstd = 0.1', "parameters.0.mean: must be a finite"),
], ids=["grid value", "range", "uniform bound", "normal mean"])
def test_sweep_specs_refuse_non_finite_numbers(tmp_path, parameter, message):
    from cooplift.sweep import SweepError, load_spec
    f = tmp_path / "s.toml"
    f.write_text(f'base = "thesis/3.2.2"\n[[parameters]]\npath = "payload.mass"\n{parameter}\n')
    with pytest.raises(SweepError) as e:
        load_spec(f)
    assert message in str(e.value) and "\n" not in str(e.value), e.value
