"""The ``cooplift`` command line: list, run, reproduce."""

from __future__ import annotations

import os
import sys
import time
import warnings
from contextlib import contextmanager
from pathlib import Path
from typing import Optional

import typer
import typer.core
from rich.console import Console
from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn



def _plain(params):
    """Flags without a type in the help (typer 0.2x writes ``<bool>`` after each)."""
    for p in params:
        if getattr(p, "is_flag", False) and p.metavar is None:
            p.metavar = ""
    return params


class _Command(typer.core.TyperCommand):
    """A command whose help has the usual form whatever typer's version: flags without a
    type, required arguments as NAME in the usage line (typer 0.2x writes ``{name}``)."""

    def get_params(self, ctx):
        return _plain(super().get_params(ctx))

    def collect_usage_pieces(self, ctx):
        return [p.replace("{", "").replace("}", "").upper()
                for p in super().collect_usage_pieces(ctx)]


class _Group(typer.core.TyperGroup):
    """The command group: its commands and subgroups get the help of :class:`_Command`."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        _adopt(self)

    def get_params(self, ctx):
        return _plain(super().get_params(ctx))


def _adopt(group):
    for cmd in group.commands.values():
        if type(cmd) is typer.core.TyperCommand:
            cmd.__class__ = _Command
        elif type(cmd) is typer.core.TyperGroup:
            cmd.__class__ = _Group
            _adopt(cmd)


# --install-completion / --show-completion for bash, zsh, fish, PowerShell; the help is
# the docstring of the group's callback (_main)
app = typer.Typer(cls=_Group, no_args_is_help=True, rich_markup_mode="markdown")
from .hardware.cli import arm_app  # noqa: E402

app.add_typer(arm_app, name="arm", help="Talk to the arm's servo controller (thesis Ch. 7).")
# soft_wrap: a line printed is one line, whatever the width (a pipe or file is 80 columns)
err = Console(stderr=True, soft_wrap=True)
out = Console(soft_wrap=True)


def _version(asked: bool) -> None:
    """``--version``: this package's version and those a bug report needs, read from the
    installed metadata (importing numba would take longer than the answer)."""
    if asked:
        from importlib.metadata import version  # noqa: PLC0415
        import platform  # noqa: PLC0415

        from . import __version__  # noqa: PLC0415

        out.print(f"cooplift {__version__} (numba {version('numba')}, numpy {version('numpy')}, "
                  f"Python {platform.python_version()})", markup=False, highlight=False)
        raise typer.Exit()


@app.callback()
def _main(version: bool = typer.Option(False, "--version", callback=_version, is_eager=True,
                                       help="print the version and exit")):
    """Simulate and control teams of quadcopters that carry a payload together."""


def _fail(message: str, code: int = 2):
    err.print(f"error: {message}", markup=False, highlight=False, soft_wrap=True)
    raise typer.Exit(code)


COMPILING = "compiling the simulation core (first run only)"


def _notice(bar, task, name=""):
    """Say that the core compiles: in the progress bar at a terminal, else on a line of its
    own (a captured or redirected stderr shows no live bar); nothing with --quiet."""
    if bar.disable:
        return
    if err.is_terminal:
        bar.update(task, info=COMPILING)
    else:
        err.print(f"{name}{': ' if name else ''}{COMPILING}", markup=False, highlight=False)


def _progress(quiet: bool = False):
    return Progress(TextColumn("{task.description}"), BarColumn(), TextColumn("{task.fields[info]}"),
                    TimeElapsedColumn(), console=err, transient=True, disable=quiet)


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
    # the titles straight from the TOML files (each built-in has its own): no validation,
    # so no pydantic or numpy to import, and the answer is immediate
    if sys.version_info >= (3, 11):
        import tomllib
    else:  # pragma: no cover
        import tomli as tomllib

    root = Path(__file__).parent / "scenarios"
    paths = sorted(root.rglob("*.toml"))
    names = [p.relative_to(root).with_suffix("").as_posix() for p in paths]
    width = max(map(len, names))
    for name, path in zip(names, paths):
        title = tomllib.loads(path.read_text()).get("title", "")
        out.print(f"{name:{width}s}  {title}", markup=False, highlight=False)


@app.command()
def run(scenario: str = typer.Argument(..., help="built-in name (see `list`) or TOML file"),
        out_dir: Optional[Path] = typer.Option(
            None, "--out", help="directory for the results (default: runs/SCENARIO/)"),
        csv: bool = typer.Option(False, "--csv", help="also write trajectory.csv"),
        pdf: bool = typer.Option(False, "--pdf", help="also write figures as PDF"),
        view: bool = typer.Option(False, "--view", help="also write the 3D viewer view.html"),
        quiet: bool = QUIET):
    """Run one scenario: writes trajectory.npz, summary.json and the scenario's figures.

    Exit code 0 on success, 1 if the run failed numerically (the trajectory up to the failure
    is still written), 2 for bad input (nothing is written), 130 when interrupted (the files
    written so far are complete; no partial file is left)."""
    from .loading import load_scenario
    from .plot.drawer import beside
    from .reproduce import run_to_dir
    from .schema import ScenarioError, ScenarioWarning

    try:
        sc = load_scenario(scenario)
    except ScenarioError as e:
        _fail(str(e))
    warnings.simplefilter("ignore", ScenarioWarning)   # printed below, once, on one line
    out_dir = out_dir or Path("runs") / sc.name
    try:
        with _progress(quiet) as bar, beside() as drawer:   # figures on the other core
            info = f"simulating {sc.simulation.t_final:g} s"
            task = bar.add_task(sc.name, total=1.0, info=info)
            summary = run_to_dir(
                sc, out_dir, ("png", "pdf") if pdf else ("png",),
                progress=lambda f: bar.update(task, completed=f, info=info),
                on_compile=lambda: _notice(bar, task),
                phase=lambda what: bar.update(task, info=what), view=view, drawer=drawer)
            if csv:
                from .trajectory import Trajectory

                bar.update(task, info="writing trajectory.csv")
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


@app.command()
def show(scenario: str = typer.Argument(..., help="built-in name (see `list`) or TOML file")):
    """Print a scenario as TOML after `extends` and with every default filled in.

    Exit code 0, or 2 for a scenario that does not load."""
    import tomli_w

    from .loading import load_scenario
    from .schema import ScenarioError

    try:
        sc = load_scenario(scenario)
    except ScenarioError as e:
        _fail(str(e))
    out.print(f"# {scenario}: resolved (extends applied, defaults filled in)\n"
              + tomli_w.dumps(_without_none(sc.model_dump(mode="json"))),
              markup=False, highlight=False, end="")


def _without_none(doc):
    """``doc`` without its None values, which TOML cannot write (an absent key is None)."""
    if isinstance(doc, dict):
        return {k: _without_none(v) for k, v in doc.items() if v is not None}
    if isinstance(doc, list):
        return [_without_none(v) for v in doc]
    return doc


@app.command()
def schema(out_file: Optional[Path] = typer.Option(
        None, "--out", help="file to write (default: print it)")):
    """Write the JSON Schema of scenario files, for an editor's completion and checking
    (docs/scenarios.md)."""
    import json

    from .atomic import atomic_path
    from .schema import Scenario

    doc = {"$schema": "https://json-schema.org/draft/2020-12/schema",
           **Scenario.model_json_schema()}
    # a file may start from another one (loading.read_document), and then need not repeat
    # the keys it requires
    doc["properties"]["extends"] = {"type": "string", "title": "Extends", "description":
                                    "a built-in scenario name or a TOML file to start from"}
    doc["if"] = {"required": ["extends"]}
    doc["else"] = {"required": doc.pop("required", [])}
    text = json.dumps(doc, indent=2) + "\n"
    if out_file is None:
        out.print(text, markup=False, highlight=False, end="")
        return
    with atomic_path(out_file) as tmp:
        tmp.write_text(text)
    err.print(f"JSON Schema of scenario files: {out_file}", markup=False, highlight=False)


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
def view(run_dir: Path = typer.Argument(..., help="a directory written by `cooplift run`"),
         out_file: Optional[Path] = typer.Option(
             None, "--out", help="file to write (default: RUN_DIR/view.html)"),
         camera: str = typer.Option("follow", help="follow the payload, or fixed"),
         quiet: bool = QUIET):
    """Write the interactive 3D viewer of a run: one HTML file that opens offline in a
    browser, with a time slider, play and pause, and the main time plots beside.

    Exit code 0 on success, 2 for bad input (nothing is written)."""
    from .view import write_view

    if camera not in ("follow", "fixed"):
        _fail(f"--camera: 'follow' or 'fixed', got '{camera}'")
    traj = _load_run(run_dir)
    path = out_file or run_dir / "view.html"
    with _status(f"writing {path}", quiet):
        write_view(traj, path, camera)
    out.print(f"viewer: {path}", markup=False, highlight=False)


@app.command()
def reproduce(out_dir: Path = typer.Option(Path("results"), "--out", help="output directory"),
              only: Optional[str] = typer.Option(None, help="comma-separated experiments, "
                                                 "e.g. 4.2.5,5.5.3-b"),
              jobs: int = typer.Option(os.cpu_count() or 1, "--jobs", "-j",
                                       help="experiments run at once (processes)"),
              pdf: bool = typer.Option(False, "--pdf", help="also write figures as PDF"),
              animate: bool = typer.Option(False, "--animate",
                                           help="also write GIFs of the 3D snapshot figures"),
              view: bool = typer.Option(True, "--view/--no-view",
                                        help="write each experiment's 3D viewer (view.html)"),
              quiet: bool = QUIET):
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
    with _progress(quiet) as bar:
        overall = bar.add_task(f"reproduce ({jobs} jobs)", total=len(names),
                               info=f"0/{len(names)} experiments")
        current, finished = {}, []

        def progress(name, fraction):
            if name not in current:
                current[name] = bar.add_task(f"  {name}", total=1.0, info="")
            if isinstance(fraction, str):   # a step after the simulation
                bar.update(current[name], info=fraction)
            elif fraction == rp.COMPILING:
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
            outcomes = rp.run_all(names, out_dir, jobs, formats, animate, done, progress, view)
            bar.update(overall, description="writing the report")
            counts = rp.finish(outcomes, out_dir, formats)
        except KeyboardInterrupt:   # files are renamed into place only when complete
            remove_partial(out_dir)
            _fail(f"interrupted; the experiments finished so far are in {out_dir}", 130)
    total = sum(counts.values())
    out.print(f"{total - counts['fail']}/{total} claims hold ({counts['erratum']} documented "
              f"errata); report: {out_dir / 'report.html'}", markup=False, highlight=False)
    if counts["fail"]:
        raise typer.Exit(1)


@app.command(name="compile")
def compile_(scenarios: Optional[list[str]] = typer.Argument(
                 None, metavar="[SCENARIO]...",
                 help="built-in names or TOML files (default: every built-in scenario)"),
             jobs: int = typer.Option(os.cpu_count() or 1, "--jobs", "-j",
                                      help="scenarios compiled at once (processes)"),
             quiet: bool = QUIET):
    """Compile the scenarios' kernels into numba's cache ahead of their runs, so that each
    first run starts in seconds: for a container image or a cluster node prepared once.

    Exit code 0, 2 for bad input (no kernel is compiled), 130 when interrupted (what was
    compiled stays in the cache)."""
    from .loading import builtin_names, load_scenario
    from .precompile import prepare_all
    from .schema import ScenarioError

    if jobs < 1:   # before loading: every built-in scenario takes about a second
        _fail(f"--jobs: must be at least 1, got {jobs}")
    try:
        loaded = {name: load_scenario(name) for name in scenarios or builtin_names()}
    except ScenarioError as e:
        _fail(str(e))
    names = list(loaded)
    jobs = min(jobs, len(names))
    t0 = time.perf_counter()
    with _progress(quiet) as bar:
        task = bar.add_task(f"compile ({jobs} jobs)", total=len(names),
                            info=f"0/{len(names)} scenarios")

        def done(name, seconds):
            bar.update(task, advance=1, info=f"{name} ({seconds:.1f} s)")

        try:
            prepare_all(loaded, jobs, done)
        except KeyboardInterrupt:
            _fail("interrupted; the kernels compiled so far are in the cache", 130)
    out.print(f"{len(names)} scenario{'s' if len(names) > 1 else ''} ready in "
              f"{time.perf_counter() - t0:.1f} s -> {os.environ.get('NUMBA_CACHE_DIR')}",
              markup=False, highlight=False)


@app.command()
def sweep(spec: Path = typer.Argument(..., help="sweep spec (TOML), see docs/sweeps.md"),
          out_dir: Optional[Path] = typer.Option(
            None, "--out", help="directory for the results (default: runs/SCENARIO/)"),
          scheduler: Optional[str] = typer.Option(
              None, "--scheduler", help="Dask scheduler, e.g. tcp://host:8786 (default: run "
              "here on all cores)"),
          resume: bool = typer.Option(False, "--resume", help="continue a sweep in --out, "
                                      "skipping its finished batches"),
          batch_size: Optional[int] = typer.Option(None, "--batch-size",
                                                   help="runs per batch (default: the spec's)"),
          quiet: bool = QUIET):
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
                  TimeRemainingColumn(), console=err, transient=True, disable=quiet) as bar:
        task = bar.add_task(plan.spec.name, total=plan.n_runs, rate="")

        def progress(done):
            start.setdefault("done", done)
            new, wall = done - start["done"], time.perf_counter() - t0
            bar.update(task, completed=done, rate=f"{new / wall:.1f}/s" if new else "")

        try:
            table = run_sweep(plan, out_dir, scheduler, resume, progress)
            bar.update(task, description=f"{plan.spec.name}: drawing the summary plots")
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


@app.command()
def stability(scenario: str = typer.Argument(..., help="built-in name (see `list`) or TOML file"),
              param: str = typer.Option(..., "--param", help="parameter path, e.g. "
                                        "control.payload_attitude.k_Omega"),
              range_: str = typer.Option(..., "--range", help="LO:HI"),
              param2: Optional[str] = typer.Option(None, "--param2", help="second parameter"),
              range2: Optional[str] = typer.Option(None, "--range2", help="LO:HI"),
              points: int = typer.Option(21, "--points", help="grid points per parameter"),
              jobs: Optional[int] = typer.Option(None, "--jobs", "-j", help="processes for "
                                                 "the rows of a map (default: every core)"),
              out_dir: Path = typer.Option(..., "--out", help="directory for the results")):
    """Scan the largest real part of the linearized closed loop's eigenvalues over one or two
    parameters; find the boundaries by bisection; write stability.json and stability.png.

    Exit code 0 on success, 2 for bad input (nothing is written)."""
    from .loading import load_scenario
    from .schema import ScenarioError
    from .stability import StabilityError, parse_range, stability_region

    try:
        sc = load_scenario(scenario)
        lo, hi = parse_range(range_, "--range")
        lo2 = hi2 = None
        if (param2 is None) != (range2 is None):
            raise StabilityError("--param2 and --range2 go together")
        if range2 is not None:
            lo2, hi2 = parse_range(range2, "--range2")
        if points < 3:
            raise StabilityError(f"--points {points}: at least 3")
        if jobs is not None and jobs < 1:
            raise StabilityError(f"--jobs {jobs}: at least 1")
        region = stability_region(sc, param, lo, hi, param2, lo2, hi2, points=points,
                                  jobs=jobs)
    except (ScenarioError, StabilityError) as e:
        _fail(str(e).splitlines()[0])
    region.write(out_dir)
    if param2 is None:
        spans = ", ".join(f"[{a:.6g}, {b:.6g}]" for a, b in region.intervals) or "none"
        out.print(f"{sc.name}: {param} stable on {spans}; boundaries "
                  f"{', '.join(f'{b:.6g}' for b in region.boundaries) or 'none'} -> {out_dir}",
                  markup=False, highlight=False)
    else:
        out.print(f"{sc.name}: {len(region.boundaries)} boundary points over {param} x "
                  f"{param2} -> {out_dir}", markup=False, highlight=False)
