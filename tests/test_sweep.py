"""Sweeps: spec validation, reproducible draws independent of batching and workers, an
interrupted sweep resumed, and a sweep on a real Dask cluster that loses a worker."""

import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from cooplift.sweep import INVALID, SweepError, load_spec, run_batch, run_sweep

from _support import cooplift

SPEC = """
name = "mini"
base = "thesis/4.2.5"
seed = {seed}
samples = {samples}
batch_size = {batch}
overrides = {{ "simulation.t_final" = {t_final} }}
[[parameters]]
path = "payload.mass"
grid = [1.0, 2.0]
[[parameters]]
path = ["control.Gamma[0]", "control.Gamma[1]"]
name = "Gamma_xy"
distribution = "log-uniform"
low = 5.0
high = 20.0
[[parameters]]
path = "agents[*].mass_estimate"
distribution = "uniform"
low = 0.0
high = 1.5
[[parameters]]
path = "control.estimation.gain"
distribution = "normal"
mean = 1.0
std = 0.5
"""


def spec_file(tmp_path, name="spec.toml", seed=7, samples=4, batch=3, t_final=0.5):
    path = tmp_path / name
    path.write_text(SPEC.format(seed=seed, samples=samples, batch=batch, t_final=t_final))
    return path


SHIPPED = Path(__file__).parent.parent / "sweeps"


@pytest.mark.parametrize("name, method, dt", [("monte-carlo", "rk4", 0.005),
                                              ("mass-gain", "rk8", 0.01)])
def test_shipped_specs_load_and_integrate_as_documented(name, method, dt):
    """The specs under sweeps/ validate, and their runs use the step their comments state
    (monte-carlo overrides its base's RK8 at 10 ms with RK4 at 5 ms)."""
    plan = load_spec(SHIPPED / f"{name}.toml")
    sim = plan.scenario(*plan.draws(plan.n_runs - 1)).simulation
    assert (sim.method, sim.dt, sim.t_final) == (method, dt, 20.0)


def assert_same_rows(a, b):
    assert a.schema == b.schema and a.num_rows == b.num_rows
    for name in a.column_names:
        x, y = (t.column(name).to_numpy(zero_copy_only=False) for t in (a, b))
        if x.dtype.kind == "f":
            assert np.array_equal(x, y, equal_nan=True), name
        else:
            assert (x == y).all(), name


# ---------------------------------------------------------------------------- the spec

BAD = [
    ("unknown key", lambda s: s.replace('name = "mini"', 'name = "mini"\nrunz = 3'),
     "runz: unknown key"),
    ("grid and draw", lambda s: s.replace("grid = [1.0, 2.0]", "grid = [1.0]\ndistribution = "
                                          "'uniform'\nlow = 1.0\nhigh = 2.0"),
     "parameters.0: give exactly one of grid or distribution"),
    ("inverted bounds", lambda s: s.replace("low = 5.0", "low = 50.0"),
     "parameters.1: high must be greater than low"),
    ("log of zero", lambda s: s.replace("low = 5.0", "low = 0.0"),
     "parameters.1: low must be positive for a log-uniform draw"),
    ("normal without std", lambda s: s.replace("std = 0.5\n", ""),
     "parameters.3: std is required for distribution = 'normal'"),
    ("bad distribution", lambda s: s.replace('"log-uniform"', '"gamma"'),
     "parameters.1.distribution: Input should be 'uniform', 'normal' or 'log-uniform'"),
    ("bad path", lambda s: s.replace('path = "payload.mass"', 'path = "payload.mas"'),
     "parameters.0.path: thesis/4.2.5: payload.mas: unknown key"),
    ("bad index", lambda s: s.replace("control.Gamma[1]", "control.Gamma[5]"),
     "parameters.1.path: override control.Gamma[5]: index 5 out of range"),
    ("unknown base", lambda s: s.replace("thesis/4.2.5", "thesis/9.9"),
     "base: thesis/9.9: no such built-in scenario"),
    ("bad metric", lambda s: s + '[[metrics]]\nname = "x"\nquantity = "speed"\n',
     "metrics.0.quantity: Input should be"),
    ("settle without band", lambda s: s + '[[metrics]]\nname = "x"\nquantity = "thrust"\n'
     'reduce = "settle"\n', "metrics.0: band is required for reduce = 'settle'"),
    ("reserved column", lambda s: s.replace('name = "Gamma_xy"', 'name = "seed"'),
     "column name 'seed' is used twice or reserved"),
]


@pytest.mark.parametrize("label, edit, message", BAD, ids=[b[0] for b in BAD])

def test_bad_spec_is_rejected_naming_the_field(tmp_path, label, edit, message):
    path = tmp_path / "bad.toml"
    path.write_text(edit(SPEC.format(seed=1, samples=2, batch=2, t_final=0.5)))
    with pytest.raises(SweepError) as e:
        load_spec(path)
    assert message in str(e.value) and "\n" not in str(e.value)


def test_cli_rejects_a_bad_spec_with_one_line_and_writes_nothing(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text(SPEC.format(seed=1, samples=2, batch=2, t_final=0.5).replace(
        "high = 20.0", "high = 2.0"))
    p = cooplift("sweep", str(path), "--out", str(tmp_path / "out"), background=True)
    _, stderr = p.communicate(timeout=120)
    assert p.returncode == 2
    assert stderr.strip().splitlines() == [
        f"error: {path}: parameters.1: high must be greater than low"]
    assert not (tmp_path / "out").exists()


# ---------------------------------------------------------------------------- draws

def test_draws_are_reproducible_and_independent_of_batching(tmp_path):
    plan = load_spec(spec_file(tmp_path, batch=3))
    other = load_spec(spec_file(tmp_path, batch=5))
    assert plan.n_runs == 8 and plan.n_batches == 3 and other.n_batches == 2
    runs = [plan.draws(r) for r in range(plan.n_runs)]
    assert runs == [other.draws(r) for r in range(plan.n_runs)]
    assert [v["payload.mass"] for v, _ in runs] == [1.0] * 4 + [2.0] * 4   # grid, then samples
    assert len({s for _, s in runs}) == 8 and len({v["Gamma_xy"] for v, _ in runs}) == 8
    reseeded = load_spec(spec_file(tmp_path, seed=8))
    assert all(reseeded.draws(r)[0]["Gamma_xy"] != runs[r][0]["Gamma_xy"] for r in range(8))
    # the rows of a batch do not depend on which batch (or worker) computed them
    three = pa.concat_tables(run_batch(plan.payload(), b) for b in range(3))
    two = pa.concat_tables(run_batch(other.payload(), b, threads=1) for b in range(2))
    assert three.column("run").to_pylist() == list(range(8))
    assert_same_rows(three, two)
    assert three.column("ok").to_pylist() == [True] * 8


def test_draws_follow_their_distributions(tmp_path):
    plan = load_spec(spec_file(tmp_path, samples=2000))
    d = [plan.draws(r)[0] for r in range(0, 4000, 2)]
    g = np.log([v["Gamma_xy"] for v in d])
    u = np.array([v["agents[*].mass_estimate"] for v in d])
    n = np.array([v["control.estimation.gain"] for v in d])
    # log-uniform on [5, 20]: log uniform on [log 5, log 20]; 2000 draws: 4-sigma bands
    assert np.log(5) <= g.min() and g.max() <= np.log(20)
    assert g.mean() == pytest.approx(np.log(10), abs=4 * np.log(4) / np.sqrt(12 * 2000))
    assert 0 <= u.min() and u.max() <= 1.5 and u.mean() == pytest.approx(0.75, abs=0.04)
    assert n.mean() == pytest.approx(1.0, abs=0.045) and n.std() == pytest.approx(0.5, abs=0.035)


def test_invalid_draws_are_rows_with_the_reason(tmp_path):
    path = tmp_path / "neg.toml"
    path.write_text(SPEC.format(seed=1, samples=6, batch=12, t_final=0.2).replace(
        "std = 0.5", "std = 3.0"))
    table = run_batch(load_spec(path).payload(), 0)
    bad = [r for r in table.to_pylist() if r["control.estimation.gain"] <= 0]
    assert bad and all(r["status_code"] == INVALID and not r["ok"] and np.isnan(r["max_thrust"])
                       and "estimation.gain: Input should be greater than 0" in r["status_message"]
                       for r in bad)
    assert all(r["ok"] for r in table.to_pylist() if r["control.estimation.gain"] > 0)


# ---------------------------------------------------------------------------- execution

@pytest.fixture(scope="module")
def local(tmp_path_factory):
    """The reference: the sweep of 36 runs (t_final 1 s) run here, uninterrupted."""
    tmp = tmp_path_factory.mktemp("local")
    spec = spec_file(tmp, samples=18, batch=2, t_final=1.0)
    return spec, run_sweep(load_spec(spec), tmp / "out")


def _wait_for_batches(out, proc, count, timeout=120):
    t0 = time.time()
    while len(list((out / "batches").glob("batch-*.parquet"))) < count:
        assert proc.poll() is None, proc.communicate()
        assert time.time() - t0 < timeout
        time.sleep(0.01)


def test_local_sweep_outputs(local, tmp_path):
    spec, table = local
    plan = load_spec(spec)
    assert table.column("run").to_pylist() == list(range(36))
    assert table.column("ok").to_pylist() == [True] * 36
    assert np.all(np.diff(table.column("payload.mass").to_numpy()[::18]) == 1.0)
    assert all(np.isfinite(table.column(m.name).to_numpy()).all() for m in plan.spec.metrics
               if m.reduce != "settle")
    # thrust of a 1 kg payload share is below that of 2 kg (heavier load, more thrust)
    thrust = table.column("max_thrust").to_numpy()
    assert thrust[:18].max() < thrust[18:].min()


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGKILL], ids=["SIGINT", "SIGKILL"])
def test_interrupted_sweep_resumes_to_the_same_table(local, tmp_path, sig):
    spec, reference = local
    out = tmp_path / "out"
    # SIGINT as a terminal leaves it, also where this test runs with it ignored (started in
    # the background by a shell), which the command would inherit and so never see Ctrl-C
    proc = cooplift("sweep", str(spec), "--out", str(out), background=True,
                    preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    _wait_for_batches(out, proc, 1)
    proc.send_signal(sig)
    _, stderr = proc.communicate(timeout=120)
    written = len(list((out / "batches").glob("batch-*.parquet")))
    if sig == signal.SIGINT:   # Ctrl-C: a message and exit code 130
        assert proc.returncode == 130, stderr
        assert "continue with --resume" in stderr
    else:
        assert proc.returncode == -signal.SIGKILL
    assert 1 <= written < 18 and not (out / "runs.parquet").exists()
    assert not list(out.rglob("*.part*")) or sig == signal.SIGKILL
    (out / "batches" / ".batch-000017.part.parquet").write_bytes(b"PAR1")   # as a killed writer leaves
    again = cooplift("sweep", str(spec), "--out", str(out), background=True)
    assert again.wait(timeout=120) == 2 and "--resume" in again.communicate()[1]
    resumed = cooplift("sweep", str(spec), "--out", str(out), "--resume", background=True)
    stdout, stderr = resumed.communicate(timeout=300)
    assert resumed.returncode == 0, stderr
    assert "36 runs (36 completed)" in stdout
    assert_same_rows(pq.read_table(out / "runs.parquet"), reference)
    assert not list(out.rglob("*.part*"))
    assert sorted(p.name for p in (out / "plots").glob("hist-*.png")) == sorted(
        f"hist-{m.name}.png" for m in load_spec(spec).spec.metrics)


def _free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_dask_sweep_survives_a_dead_worker(local, tmp_path):
    spec, reference = local
    port = _free_port()
    env = dict(os.environ, NUMBA_NUM_THREADS="1")
    address = f"tcp://127.0.0.1:{port}"
    procs = [subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_scheduler", "--host",
                               "127.0.0.1", "--port", str(port), "--no-dashboard"], env=env,
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)]
    try:
        for k in range(2):   # no nanny: killing the process kills the worker for good
            procs.append(subprocess.Popen(
                [sys.executable, "-m", "distributed.cli.dask_worker", address, "--nthreads", "1",
                 "--no-nanny", "--no-dashboard", "--name", f"w{k}"], env=env,
                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
        out = tmp_path / "out"
        sweep = cooplift("sweep", str(spec), "--out", str(out), "--scheduler", address,
                         background=True)
        _wait_for_batches(out, sweep, 2)
        procs[1].kill()
        assert procs[1].wait(timeout=30) != 0
        at_kill = len(list((out / "batches").glob("batch-*.parquet")))
        print("batches written when the worker died:", at_kill)
        assert at_kill < 18
        stdout, stderr = sweep.communicate(timeout=300)
        assert sweep.returncode == 0, stderr
        assert procs[2].poll() is None   # the surviving worker did the rest
        assert_same_rows(pq.read_table(out / "runs.parquet"), reference)
    finally:
        for p in procs:
            p.kill()
            p.wait(timeout=30)


def test_bad_scheduler_address_is_one_line_and_writes_nothing(tmp_path):
    p = cooplift("sweep", str(spec_file(tmp_path)), "--out", str(tmp_path / "out"),
                 "--scheduler", "nonsense", background=True)
    _, stderr = p.communicate(timeout=120)
    assert p.returncode == 2
    assert stderr.strip().splitlines() == [
        "error: --scheduler nonsense: missing port number in address 'nonsense'"]
    assert not (tmp_path / "out").exists()
