"""The ``cooplift`` command line: list, run, reproduce."""

from __future__ import annotations

import os
import warnings
from pathlib import Path
from typing import Optional

import typer
from rich.console import Console
from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

app = typer.Typer(add_completion=False, no_args_is_help=True,
                  help="Simulate and control teams of quadcopters that carry a payload together.")
from .hardware.cli import arm_app  # noqa: E402

app.add_typer(arm_app, name="arm", help="Talk to the arm's servo controller (thesis Ch. 7).")
err = Console(stderr=True)
out = Console()


def _fail(message: str, code: int = 2):
    err.print(f"error: {message}", markup=False, highlight=False, soft_wrap=True)
    raise typer.Exit(code)


def _progress():
    return Progress(TextColumn("{task.description}"), BarColumn(), TextColumn("{task.fields[info]}"),
                    TimeElapsedColumn(), console=err, transient=True)


@app.command("list")
def list_scenarios():
    """List the built-in scenarios with their titles."""
    from .scenario import builtin_names, load_scenario

    for name in builtin_names():
        out.print(f"{name:28s} {load_scenario(name).title}", markup=False, highlight=False)


@app.command()
def run(scenario: str = typer.Argument(..., help="built-in name (see `list`) or TOML file"),
        out_dir: Path = typer.Option(..., "--out", help="directory for the results"),
        csv: bool = typer.Option(False, "--csv", help="also write trajectory.csv"),
        pdf: bool = typer.Option(False, "--pdf", help="also write figures as PDF")):
    """Run one scenario: writes trajectory.npz, summary.json and the scenario's figures.

    Exit code 0 on success, 1 if the run failed numerically (the trajectory up to the failure
    is still written), 2 for bad input (nothing is written)."""
    from .reproduce import run_to_dir
    from .scenario import ScenarioError, ScenarioWarning, load_scenario

    try:
        sc = load_scenario(scenario)
    except ScenarioError as e:
        _fail(str(e))
    warnings.simplefilter("ignore", ScenarioWarning)   # printed below, once, on one line
    with _progress() as bar:
        task = bar.add_task(sc.name, total=1.0, info=f"{sc.simulation.t_final:g} s simulated")
        summary = run_to_dir(sc, out_dir, ("png", "pdf") if pdf else ("png",),
                          progress=lambda f: bar.update(task, completed=f))
    if csv:
        from .trajectory import Trajectory

        Trajectory.load(out_dir / "trajectory.npz").to_csv(out_dir / "trajectory.csv")
    for w in summary.get("robustness", {}).get("warnings", []):
        err.print(f"warning: {w}", markup=False, highlight=False, soft_wrap=True)
    claims = summary["claims"]
    npass = sum(c["status"] != "fail" for c in claims)
    timing = summary["timing"]
    out.print(f"{sc.name}: {timing['simulated_s']:.2f} s simulated in {timing['wall_s']:.3f} s "
              f"(compile {timing['compile_s']:.2f} s), claims {npass}/{len(claims)} -> {out_dir}",
              markup=False, highlight=False)
    if not summary["status"]["ok"]:
        _fail(summary["status"]["message"], 1)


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
    report is still written), 2 for bad arguments."""
    from . import reproduce as rp

    try:
        names = rp.select(only)
    except ValueError as e:
        _fail(str(e))
    if jobs < 1:
        _fail(f"--jobs: must be at least 1, got {jobs}")
    jobs = min(jobs, len(names))
    formats = ("png", "pdf") if pdf else ("png",)
    with _progress() as bar:
        overall = bar.add_task(f"reproduce ({jobs} jobs)", total=len(names), info="")
        current = {}

        def progress(name, fraction):
            if name not in current:
                current[name] = bar.add_task(f"  {name}", total=1.0, info="")
            bar.update(current[name], completed=fraction)

        def done(o: rp.Outcome):
            if o.name in current:
                bar.remove_task(current.pop(o.name))
            claims = o.summary["claims"]
            ok = sum(c["status"] != "fail" for c in claims)
            bar.console.print(f"{o.name:16s} {o.summary['timing']['simulated_s']:6.1f} s "
                              f"simulated {o.wall_s:7.2f} s wall  claims {ok}/{len(claims)}"
                              + ("" if o.summary["status"]["ok"] else
                                 f"  ({o.summary['status']['message']})"),
                              markup=False, highlight=False)
            bar.advance(overall)

        outcomes = rp.run_all(names, out_dir, jobs, formats, animate, done, progress)
        bar.update(overall, description="report")
        counts = rp.finish(outcomes, out_dir, formats)
    total = sum(counts.values())
    out.print(f"{total - counts['fail']}/{total} claims hold ({counts['erratum']} documented "
              f"errata); report: {out_dir / 'report.html'}", markup=False, highlight=False)
    if counts["fail"]:
        raise typer.Exit(1)
