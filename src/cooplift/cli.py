"""The ``cooplift`` command line: list, run, reproduce."""

from __future__ import annotations

import os
import time
import warnings
from contextlib import contextmanager
from pathlib import Path
from typing import Optional

import typer
from rich.console import Console
from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

app = typer.Typer(add_completion=False, no_args_is_help=True, rich_markup_mode="markdown",
                  help="Simulate and control teams of quadcopters that carry a payload together.")
from .hardware.cli import arm_app  # noqa: E402

app.add_typer(arm_app, name="arm", help="Talk to the arm's servo controller (thesis Ch. 7).")
err = Console(stderr=True)
out = Console()


def _fail(message: str, code: int = 2):
    err.print(f"error: {message}", markup=False, highlight=False, soft_wrap=True)
    raise typer.Exit(code)


COMPILING = "compiling the simulation core (first run only)"


def _notice(bar, task, name=""):
    """Say that the core compiles: in the progress bar at a terminal, else on a line of its
    own (a captured or redirected stderr shows no live bar)."""
    if err.is_terminal:
        bar.update(task, info=COMPILING)
    else:
        err.print(f"{name}{': ' if name else ''}{COMPILING}", markup=False, highlight=False)


def _progress():
    return Progress(TextColumn("{task.description}"), BarColumn(), TextColumn("{task.fields[info]}"),
                    TimeElapsedColumn(), console=err, transient=True)


QUIET = typer.Option(False, "--quiet", "-q", help="no progress display (for scripts)")


@contextmanager
def _status(what: str, quiet: bool = False):
    """A spinner saying what is being done, at a terminal and unless ``quiet``."""
    if quiet or not err.is_terminal:
        yield
        return
    with err.status(what):
        yield


@app.command("list")
def list_scenarios():
    """List the built-in scenarios with their titles."""
    from .loading import builtin_names, load_scenario

    for name in builtin_names():
        out.print(f"{name:28s} {load_scenario(name).title}", markup=False, highlight=False)


@app.command()
def run(scenario: str = typer.Argument(..., help="built-in name (see `list`) or TOML file"),
        out_dir: Path = typer.Option(..., "--out", help="directory for the results"),
        csv: bool = typer.Option(False, "--csv", help="also write trajectory.csv"),
        pdf: bool = typer.Option(False, "--pdf", help="also write figures as PDF")):
    """Run one scenario: writes trajectory.npz, summary.json and the scenario's figures.

    Exit code 0 on success, 1 if the run failed numerically (the trajectory up to the failure
    is still written), 2 for bad input (nothing is written), 130 when interrupted (the files
    written so far are complete; no partial file is left)."""
    from .reproduce import run_to_dir
    from .loading import load_scenario
    from .schema import ScenarioError, ScenarioWarning

    try:
        sc = load_scenario(scenario)
    except ScenarioError as e:
        _fail(str(e))
    warnings.simplefilter("ignore", ScenarioWarning)   # printed below, once, on one line
    try:
        with _progress() as bar:
            info = f"{sc.simulation.t_final:g} s simulated"
            task = bar.add_task(sc.name, total=1.0, info=info)
            summary = run_to_dir(
                sc, out_dir, ("png", "pdf") if pdf else ("png",),
                progress=lambda f: bar.update(task, completed=f, info=info),
                on_compile=lambda: _notice(bar, task))
        if csv:
            from .trajectory import Trajectory

            Trajectory.load(out_dir / "trajectory.npz").to_csv(out_dir / "trajectory.csv")
    except KeyboardInterrupt:   # each file is renamed into place only when complete
        _fail(f"interrupted; the files in {out_dir} are those written in full so far", 130)
    for w in summary["warnings"]:
        err.print(f"warning: {w}", markup=False, highlight=False, soft_wrap=True)
    claims = summary["claims"]
    npass = sum(c["status"] != "fail" for c in claims)
    timing = summary["timing"]
    out.print(f"{sc.name}: {timing['simulated_s']:.2f} s simulated in {timing['wall_s']:.3f} s "
              f"(compile {timing['compile_s']:.2f} s), claims {npass}/{len(claims)} -> {out_dir}",
              markup=False, highlight=False)
    if not summary["status"]["ok"]:
        _fail(summary["status"]["message"], 1)


def _load_run(run_dir: Path):
    """The trajectory of a run directory (written by ``run``), or a one-line error."""
    from .trajectory import Trajectory

    path = run_dir / "trajectory.npz"
    if not path.is_file():
        _fail(f"{run_dir}: no trajectory.npz (a directory written by `cooplift run`)")
    return Trajectory.load(path)


@app.command()
def export(run_dir: Path = typer.Argument(..., help="a directory written by `cooplift run`"),
           fmt: str = typer.Option(..., "--format", "-f",
                                   help="mcap, parquet, netcdf, mat or csv"),
           out_file: Optional[Path] = typer.Option(
               None, "--out", help="file to write (default: RUN_DIR/trajectory.EXT)"),
           quiet: bool = QUIET):
    """Export a run's trajectory for other tools: MCAP (ROS 2 messages, for Foxglove and
    ros2 bag), Parquet (pandas), NetCDF (xarray), MATLAB .mat or CSV; see docs/exports.md.

    Exit code 0 on success, 2 for bad input (nothing is written)."""
    from .export import FORMATS, export as write

    if fmt not in FORMATS:
        _fail(f"--format: unknown format '{fmt}'; formats: {', '.join(FORMATS)}")
    traj = _load_run(run_dir)
    path = out_file or run_dir / f"trajectory{FORMATS[fmt]}"
    with _status(f"writing {path}", quiet):
        write(traj, fmt, path)
    out.print(f"{fmt}: {path}", markup=False, highlight=False)


@app.command()
def reproduce(out_dir: Path = typer.Option(Path("results"), "--out", help="output directory"),
              only: Optional[str] = typer.Option(None, help="comma-separated experiments, "
                                                 "e.g. 4.2.5,5.5.3-b"),
              jobs: int = typer.Option(os.cpu_count() or 1, "--jobs", "-j",
                                       help="experiments run at once (processes)"),
              pdf: bool = typer.Option(False, "--pdf", help="also write figures as PDF"),
              animate: bool = typer.Option(False, "--animate",
                                           help="also write GIFs of the 3D snapshot figures")):
    """Run every thesis experiment: figures, summaries, claims.json and report.html.

    Exit code 0 when every claim passes or is a documented erratum, 1 when any fails (the
    report is still written), 2 for bad arguments, 130 when interrupted (the files written
    so far are complete; no partial file is left)."""
    from . import reproduce as rp
    from .atomic import remove_partial

    try:
        names = rp.select(only)
    except ValueError as e:
        _fail(str(e))
    if jobs < 1:
        _fail(f"--jobs: must be at least 1, got {jobs}")
    jobs = min(jobs, len(names))
    formats = ("png", "pdf") if pdf else ("png",)
    width = max(map(len, names))
    with _progress() as bar:
        overall = bar.add_task(f"reproduce ({jobs} jobs)", total=len(names),
                               info=f"0/{len(names)} experiments")
        current, finished = {}, []

        def progress(name, fraction):
            if name not in current:
                current[name] = bar.add_task(f"  {name}", total=1.0, info="")
            if fraction == rp.COMPILING:
                _notice(bar, current[name], name)
            else:
                bar.update(current[name], completed=fraction, info="")

        def done(o: rp.Outcome):
            if o.name in current:
                bar.remove_task(current.pop(o.name))
            claims = o.summary["claims"]
            ok = sum(c["status"] != "fail" for c in claims)
            bar.console.print(f"{o.name:{width}s} {o.summary['timing']['simulated_s']:6.1f} s "
                              f"simulated {o.wall_s:7.2f} s wall  claims {ok}/{len(claims)}"
                              + ("" if o.summary["status"]["ok"] else
                                 f"  ({o.summary['status']['message']})"),
                              markup=False, highlight=False)
            finished.append(o.name)
            bar.update(overall, advance=1, info=f"{len(finished)}/{len(names)} experiments")

        try:
            outcomes = rp.run_all(names, out_dir, jobs, formats, animate, done, progress)
            bar.update(overall, description="report")
            counts = rp.finish(outcomes, out_dir, formats)
        except KeyboardInterrupt:   # files are renamed into place only when complete
            remove_partial(out_dir)
            _fail(f"interrupted; the experiments finished so far are in {out_dir}", 130)
    total = sum(counts.values())
    out.print(f"{total - counts['fail']}/{total} claims hold ({counts['erratum']} documented "
              f"errata); report: {out_dir / 'report.html'}", markup=False, highlight=False)
    if counts["fail"]:
        raise typer.Exit(1)


@app.command()
def sweep(spec: Path = typer.Argument(..., help="sweep spec (TOML), see docs/sweeps.md"),
          out_dir: Path = typer.Option(..., "--out", help="directory for the results"),
          scheduler: Optional[str] = typer.Option(
              None, "--scheduler", help="Dask scheduler, e.g. tcp://host:8786 (default: run "
              "here on all cores)"),
          resume: bool = typer.Option(False, "--resume", help="continue a sweep in --out, "
                                      "skipping its finished batches"),
          batch_size: Optional[int] = typer.Option(None, "--batch-size",
                                                   help="runs per batch (default: the spec's)")):
    """Run a parameter sweep or Monte Carlo study into runs.parquet, batches/ and plots/.

    Writes one Parquet row per run, one file per finished batch under batches/ and summary
    plots under plots/.

    Exit code 0 when every run completed, 1 when some failed (their rows say why), 2 for bad
    input, 130 when interrupted (finished batches are kept: continue with --resume; no
    partial file is left)."""
    from rich.progress import MofNCompleteColumn, TimeRemainingColumn

    from .plot.sweep import save_summary_plots
    from .sweep import SweepError, load_spec, run_sweep

    try:
        plan = load_spec(spec, batch_size)
    except SweepError as e:
        _fail(str(e))
    t0 = time.perf_counter()
    start = {}
    with Progress(TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(),
                  TextColumn("runs  {task.fields[rate]}"), TimeElapsedColumn(),
                  TimeRemainingColumn(), console=err, transient=True) as bar:
        task = bar.add_task(plan.spec.name, total=plan.n_runs, rate="")

        def progress(done):
            start.setdefault("done", done)
            new, wall = done - start["done"], time.perf_counter() - t0
            bar.update(task, completed=done, rate=f"{new / wall:.1f}/s" if new else "")

        try:
            table = run_sweep(plan, out_dir, scheduler, resume, progress)
            save_summary_plots(table, plan, out_dir / "plots")
        except SweepError as e:
            _fail(str(e))
        except KeyboardInterrupt:   # each file is renamed into place only when complete
            _fail(f"interrupted; the finished batches are in {out_dir / 'batches'}: continue "
                  f"with --resume", 130)
    ok = table.column("ok").to_numpy(zero_copy_only=False)
    wall = time.perf_counter() - t0
    out.print(f"{plan.spec.name}: {table.num_rows} runs ({int(ok.sum())} completed) in "
              f"{wall:.1f} s -> {out_dir / 'runs.parquet'}", markup=False, highlight=False)
    if not ok.all():
        _fail(f"{int((~ok).sum())} runs failed; see status_message in runs.parquet", 1)
