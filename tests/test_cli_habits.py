"""The command line's habits: fast --help, list and --version, no wrapping when piped, aligned
list, the default output folder, help without stray markup, show and schema."""

import json
import os
import resource
import sys
from pathlib import Path

import pytest

import cooplift as cl
from cooplift.loading import builtin_names

from _support import TWO_AGENTS, cooplift

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

MINI = TWO_AGENTS.replace("t_final = 0.5", "t_final = 0.2").replace(
    'name = "mini"', 'name = "mini"\ntitle = "Two agents for a moment"')


@pytest.mark.parametrize("args", [["--help"], ["list"], ["--version"]],
                         ids=["help", "list", "version"])
def test_help_and_list_answer_fast_in_a_fresh_process(args):
    """Best of three fresh processes under 0.5 s (the bound of issue 19; the interpreter's
    own start is part of it), and none of numba, scipy, matplotlib imported. The time is the
    child's CPU time (user + system), which is its wall time on an idle machine; the wall
    time is not, while the suite's other worker compiles on the same two cores."""
    best = float("inf")
    for _ in range(3):
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        r = cooplift(*args)
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        best = min(best, after.ru_utime - before.ru_utime + after.ru_stime - before.ru_stime)
        assert r.returncode == 0, r.stderr
    assert best < 0.5, f"{args}: {best:.3f} s of CPU"
    r = cooplift(*args, env={**os.environ, "PYTHONPROFILEIMPORTTIME": "1"})
    imported = {line.split("|")[-1].strip() for line in r.stderr.splitlines() if "|" in line}
    assert not imported & {"numba", "scipy", "matplotlib", "pandas", "plotly"}, args


def test_version_names_the_package_and_what_a_bug_report_needs():
    from importlib.metadata import version

    r = cooplift("--version")
    assert r.returncode == 0 and r.stderr == "", r.stderr
    assert r.stdout == (f"cooplift {cl.__version__} (numba {version('numba')}, numpy "
                        f"{version('numpy')}, Python {sys.version.split()[0]})\n")
    assert cl.__version__ == version("cooplift")   # the package says what pip installed
    assert "--version" in cooplift("--help").stdout


def test_list_is_aligned_and_not_wrapped_when_piped():
    r = cooplift("list")
    lines = r.stdout.splitlines()
    names = builtin_names()
    assert [line.split()[0] for line in lines] == names   # one line each: nothing wrapped
    assert max(map(len, lines)) > 80
    title_at = {len(line) - len(line[len(name):].lstrip()) for line, name in zip(lines, names)}
    assert title_at == {max(map(len, names)) + 2}         # every title in the same column
    assert lines[names.index("thesis/3.2.2")].endswith(cl.load_scenario("thesis/3.2.2").title)


def test_help_has_no_stray_markup():
    for args in (["--help"], ["run", "--help"], ["export", "--help"], ["arm", "joint", "--help"]):
        r = cooplift(*args, env={**os.environ, "COLUMNS": "200"})
        assert r.returncode == 0, r.stderr
        assert "<bool>" not in r.stdout and "{" not in r.stdout, (args, r.stdout)
    r = cooplift("run", "--help", env={**os.environ, "COLUMNS": "200"})
    assert "Usage: cooplift run [OPTIONS] SCENARIO" in r.stdout
    assert "--install-completion" in cooplift("--help").stdout


def test_run_without_out_writes_to_runs_scenario_and_says_so(tmp_path):
    (tmp_path / "mini.toml").write_text(MINI)
    r = cooplift("run", "mini.toml", "--quiet", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    out = tmp_path / "runs" / "mini"
    assert (out / "trajectory.npz").is_file() and (out / "summary.json").is_file()
    line = r.stdout.strip()
    assert "\n" not in line and line.endswith(f"-> {os.path.join('runs', 'mini')}"), r.stdout
    assert r.stderr == ""   # --quiet: no progress, no compiling notice


def test_show_prints_the_resolved_scenario_as_toml():
    r = cooplift("show", "thesis/5.5.3-a-zero-rate")
    assert r.returncode == 0, r.stderr
    doc = tomllib.loads(r.stdout)
    sc = cl.load_scenario("thesis/5.5.3-a-zero-rate")
    assert doc["name"] == sc.name and doc["payload"]["kind"] == "rigid"   # from its parent
    assert doc["simulation"]["t_final"] == sc.simulation.t_final
    assert doc["contact"] == {k: v for k, v in sc.contact.model_dump(mode="json").items()
                              if v is not None}
    assert "extends" not in doc
    bad = cooplift("show", "no/such")
    assert bad.returncode == 2 and len(bad.stderr.strip().splitlines()) == 1


def test_show_output_loads_back_as_the_same_scenario(tmp_path):
    """For every built-in scenario, in process: the printed TOML validates to the same model
    (a rigid payload's restated default setpoint_shape was refused once)."""
    from typer.testing import CliRunner

    from cooplift.cli import app

    for name in cl.builtin_names():
        r = CliRunner().invoke(app, ["show", name])
        assert r.exit_code == 0, r.output
        f = tmp_path / "shown.toml"
        f.write_text(r.stdout)
        assert cl.load_scenario(f) == cl.load_scenario(name), name


def test_schema_is_a_json_schema_every_builtin_scenario_meets(tmp_path):
    import jsonschema

    r = cooplift("schema", "--out", tmp_path / "scenario.schema.json")
    assert r.returncode == 0, r.stderr
    schema = json.loads((tmp_path / "scenario.schema.json").read_text())
    jsonschema.Draft202012Validator.check_schema(schema)
    validator = jsonschema.Draft202012Validator(schema)
    root = Path(cl.__file__).parent / "scenarios"
    for name in builtin_names():   # the files as written, shorthands and extends too
        validator.validate(tomllib.loads((root / f"{name}.toml").read_text()))
    doc = tomllib.loads(MINI)
    validator.validate(doc)
    doc["simulation"]["tfinal"] = 3   # a misspelt key is flagged, as the loader flags it
    with pytest.raises(jsonschema.ValidationError, match="tfinal"):
        validator.validate(doc)
    assert json.loads(cooplift("schema").stdout) == schema
