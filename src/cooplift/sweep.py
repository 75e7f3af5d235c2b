"""Parameter sweeps and Monte Carlo studies: a TOML spec, its runs, and their execution in
batches, locally (all cores, one thread each) or as tasks on a Dask distributed cluster.

A spec names a base scenario, parameters by path (``payload.mass``, ``agents[*].mass``,
``control.Gamma[2]``, ``control.estimation.graph``; the syntax of
:func:`scenario.apply_overrides`), each a grid or a seeded random draw, and the metrics to
compute. Runs are numbered: grid points in order (the last parameter varies fastest), each
repeated ``samples`` times with fresh draws. Run r's draws come from a generator keyed by
(seed, r) alone, so they do not depend on batching or on the number of workers. Each batch of
runs is a pure function of the spec and its index (:func:`run_batch`), written to its own
Parquet file under a temporary name and renamed; a resumed sweep skips the files present.
"""

from __future__ import annotations

import hashlib
import json
from collections import deque
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Annotated, Any, Callable, Literal, Optional, Union

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
from pydantic import (BaseModel, ConfigDict, Discriminator, Field, Tag, ValidationError,
                      model_validator)

from . import __version__
from .atomic import atomic_path, remove_partial
from .batch import QUANTITIES, REDUCTIONS, Metric, simulate_batch
from .integrate import TABLEAUX
from .loading import apply_overrides, format_error, from_dict, read_document, tomllib
from .schema import ScenarioError

#: Columns every run has besides its parameters and metrics.
RUN_COLUMNS = ("run", "seed", "ok", "status_code", "status_time", "status_message")
#: status_code of a run whose drawn parameters the scenario schema rejects.
INVALID = -1


class SweepError(ValueError):
    """A sweep spec was rejected, or an output directory does not fit it; one line."""


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)


class Range(_Model):
    """A grid of ``num`` values from ``start`` to ``stop`` (inclusive), linear or logarithmic."""

    start: float
    stop: float
    num: int = Field(ge=1)
    scale: Literal["linear", "log"] = "linear"

    @model_validator(mode="after")
    def _positive(self):
        if self.scale == "log" and not (self.start > 0 and self.stop > 0):
            raise ValueError("start and stop must be positive for scale = 'log'")
        return self

    def values(self) -> list[float]:
        f = np.geomspace if self.scale == "log" else np.linspace
        return f(self.start, self.stop, self.num).tolist()


def _finite(v) -> bool:
    """Whether every number in a grid value (a number, or lists and tables of them) is finite."""
    if isinstance(v, float):
        return np.isfinite(v)
    if isinstance(v, dict):
        v = list(v.values())
    return all(map(_finite, v)) if isinstance(v, list) else True


class Parameter(_Model):
    """One swept quantity: a grid (``grid``) or a random draw (``distribution``), set at one
    or several scenario paths (e.g. both horizontal gains)."""

    path: Union[str, list[str]]
    name: Optional[str] = None
    # a table is a Range, anything else a list (so that errors name the Range's fields)
    grid: Optional[Annotated[Union[Annotated[list[Any], Tag("as-values")],
                                   Annotated[Range, Tag("as-range")]],
                             Discriminator(lambda v: "as-range" if isinstance(v, (dict, Range))
                                           else "as-values")]] = None
    distribution: Optional[Literal["uniform", "normal", "log-uniform"]] = None
    low: Optional[float] = None       # uniform, log-uniform
    high: Optional[float] = None
    mean: Optional[float] = None      # normal
    std: Optional[float] = None

    @model_validator(mode="after")
    def _kind(self):
        if (self.grid is None) == (self.distribution is None):
            raise ValueError("give exactly one of grid or distribution")
        if isinstance(self.grid, list) and not self.grid:
            raise ValueError("grid must not be empty")
        for j, v in enumerate(self.values or ()):
            if not _finite(v):
                raise ValueError(f"grid.{j}: must hold finite numbers, got {v}")
        d = self.distribution
        need = {"uniform": ("low", "high"), "log-uniform": ("low", "high"),
                "normal": ("mean", "std"), None: ()}[d]
        for k in ("low", "high", "mean", "std"):
            if (getattr(self, k) is not None) != (k in need):
                raise ValueError(f"{k} is {'required' if k in need else 'not used'} for "
                                 f"{f'distribution = {d!r}' if d else 'a grid'}")
        if d in ("uniform", "log-uniform") and not self.high > self.low:
            raise ValueError("high must be greater than low")
        if d == "log-uniform" and not self.low > 0:
            raise ValueError("low must be positive for a log-uniform draw")
        if d == "normal" and not self.std > 0:
            raise ValueError("std must be positive")
        return self

    @property
    def paths(self) -> list[str]:
        return [self.path] if isinstance(self.path, str) else list(self.path)

    @property
    def column(self) -> str:
        return self.name or self.paths[0]

    @property
    def values(self) -> Optional[list]:
        return self.grid.values() if isinstance(self.grid, Range) else self.grid

    @property
    def numeric(self) -> bool:
        """Whether the column holds numbers (else each value is stored as JSON text)."""
        return self.grid is None or all(isinstance(v, (int, float)) and not isinstance(v, bool)
                                        for v in self.values)

    def draw(self, rng: np.random.Generator) -> float:
        if self.distribution == "uniform":
            return float(rng.uniform(self.low, self.high))
        if self.distribution == "normal":
            return float(rng.normal(self.mean, self.std))
        return float(np.exp(rng.uniform(np.log(self.low), np.log(self.high))))

    def example(self):
        """A value to check the paths with: the first grid value or the middle of the draw."""
        if self.grid is not None:
            return self.values[0]
        if self.distribution == "normal":
            return self.mean
        if self.distribution == "log-uniform":
            return float(np.sqrt(self.low * self.high))
        return 0.5 * (self.low + self.high)


class MetricSpec(_Model):
    """A metric column: ``reduce`` (final, max, settle) of a quantity of batch.QUANTITIES."""

    name: str
    quantity: Literal[tuple(QUANTITIES)]  # type: ignore[valid-type]
    reduce: Literal[tuple(REDUCTIONS)] = "final"  # type: ignore[valid-type]
    band: Optional[float] = None

    @model_validator(mode="after")
    def _band(self):
        if (self.reduce == "settle") != (self.band is not None):
            raise ValueError("band is required for reduce = 'settle' and only for it")
        if self.band is not None and not self.band > 0:
            raise ValueError("band must be positive")
        return self

    def metric(self) -> Metric:
        return Metric(self.name, self.quantity, self.reduce, self.band or 0.0)


DEFAULT_METRICS = [
    MetricSpec(name="final_velocity_error", quantity="velocity_error"),
    MetricSpec(name="final_force_error", quantity="force_error"),
    MetricSpec(name="final_estimate_error", quantity="estimate_error"),
    MetricSpec(name="velocity_settle_time", quantity="velocity_error", reduce="settle", band=0.01),
    MetricSpec(name="max_thrust", quantity="thrust", reduce="max"),
    MetricSpec(name="max_tilt", quantity="tilt", reduce="max"),
]


class Sweep(_Model):
    name: str = "sweep"
    description: str = ""
    base: str                                   # built-in scenario name or TOML path
    overrides: dict[str, Any] = {}              # fixed changes to the base, by path
    seed: int = Field(0, ge=0)
    samples: int = Field(1, ge=1)               # random draws per grid point
    batch_size: int = Field(64, ge=1)
    parameters: list[Parameter] = Field(min_length=1)
    metrics: list[MetricSpec] = DEFAULT_METRICS

    @model_validator(mode="after")
    def _columns(self):
        names = [p.column for p in self.parameters] + [m.name for m in self.metrics]
        for k in names:
            if names.count(k) > 1 or k in RUN_COLUMNS:
                raise ValueError(f"column name '{k}' is used twice or reserved "
                                 f"({', '.join(RUN_COLUMNS)})")
        if self.samples > 1 and all(p.grid is not None for p in self.parameters):
            raise ValueError("samples > 1 needs at least one random parameter")
        return self

    @property
    def grid_shape(self) -> tuple[int, ...]:
        return tuple(len(p.values) for p in self.parameters if p.grid is not None)

    @property
    def n_runs(self) -> int:
        return int(np.prod(self.grid_shape, dtype=int)) * self.samples


class Plan:
    """A validated spec with its base scenario document: the runs of the sweep, by index."""

    def __init__(self, spec: Sweep, base_doc: dict, batch_size: Optional[int] = None):
        self.spec = spec
        self.base_doc = base_doc
        self.batch_size = batch_size or spec.batch_size
        self.n_runs = spec.n_runs
        self.n_batches = -(-self.n_runs // self.batch_size)

    # --------------------------------------------------------------------- identity
    def payload(self) -> dict:
        """Everything a worker needs (JSON-able): the spec, the base document, the batching."""
        return {"spec": self.spec.model_dump(mode="json"), "base": self.base_doc,
                "batch_size": self.batch_size, "version": __version__}

    @classmethod
    def from_payload(cls, payload: dict) -> "Plan":
        return cls(Sweep.model_validate(payload["spec"]), payload["base"], payload["batch_size"])

    def digest(self) -> str:
        text = json.dumps(self.payload(), sort_keys=True, default=float)
        return hashlib.sha256(text.encode()).hexdigest()

    # --------------------------------------------------------------------- runs
    def draws(self, r: int) -> tuple[dict, int]:
        """Column values of run r's parameters and its seed: from (seed, r) alone."""
        spec = self.spec
        g, _ = divmod(r, spec.samples)
        grid_params = [p for p in spec.parameters if p.grid is not None]
        index = np.unravel_index(g, spec.grid_shape) if grid_params else ()
        rng = np.random.default_rng(np.random.SeedSequence(spec.seed, spawn_key=(r, 0)))
        seed = int(np.random.SeedSequence(spec.seed, spawn_key=(r, 1)).generate_state(1)[0])
        values, k = {}, 0
        for p in spec.parameters:   # drawn in spec order, one generator per run
            if p.grid is not None:
                values[p.column] = p.values[int(index[k])]
                k += 1
            else:
                values[p.column] = p.draw(rng)
        return values, seed

    def overrides(self, values: dict, seed: int) -> dict:
        ov = {path: values[p.column] for p in self.spec.parameters for path in p.paths}
        ov["simulation.seed"] = seed
        return ov

    def scenario(self, values: dict, seed: int):
        return from_dict(apply_overrides(self.base_doc, self.overrides(values, seed)),
                         self.spec.base)

    def batch_runs(self, b: int) -> range:
        return range(b * self.batch_size, min(self.n_runs, (b + 1) * self.batch_size))

    def schema(self) -> pa.Schema:
        fields = [("run", pa.int64()), ("seed", pa.int64())]
        fields += [(p.column, pa.float64() if p.numeric else pa.string())
                   for p in self.spec.parameters]
        fields += [(m.name, pa.float64()) for m in self.spec.metrics]
        fields += [("ok", pa.bool_()), ("status_code", pa.int64()), ("status_time", pa.float64()),
                   ("status_message", pa.string())]
        return pa.schema(fields)


def load_spec(path: str | Path, batch_size: Optional[int] = None) -> Plan:
    """Read and validate a sweep spec and its base scenario; raises :class:`SweepError`.

    The base is a built-in scenario name or a TOML path relative to the spec's folder. Each
    parameter path is checked by building the base with the parameter's example value.
    """
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text())
    except FileNotFoundError:
        raise SweepError(f"{path}: no such sweep spec") from None
    except tomllib.TOMLDecodeError as e:
        raise SweepError(f"{path}: malformed TOML: {e}") from None
    try:
        spec = Sweep.model_validate(data)
    except ValidationError as e:
        raise SweepError(format_error(e, str(path), 'sweep')) from None
    base = spec.base
    if base.endswith(".toml") and not Path(base).is_absolute():
        base = str(path.parent / base)
    try:
        doc, _ = read_document(base)
        doc = apply_overrides(doc, spec.overrides)
        sc = from_dict(doc, spec.base)
    except ScenarioError as e:
        raise SweepError(f"{path}: base: {e}") from None
    if sc.simulation.method not in TABLEAUX:
        raise SweepError(f"{path}: base: simulation.method: sweeps integrate with a fixed step "
                         f"({', '.join(TABLEAUX)}), not {sc.simulation.method}")
    for k, p in enumerate(spec.parameters):
        try:
            from_dict(apply_overrides(doc, {q: p.example() for q in p.paths}), spec.base)
        except ScenarioError as e:
            raise SweepError(f"{path}: parameters.{k}.path: {e}") from None
    if batch_size is not None and batch_size < 1:
        raise SweepError("--batch-size: must be at least 1")
    return Plan(spec, doc, batch_size)


def run_batch(payload: dict, b: int, threads: Optional[int] = None) -> pa.Table:
    """Batch b of a sweep as a table, one row per run: a pure function of its arguments (so
    a Dask task may be retried anywhere). Runs whose draws the scenario schema rejects are
    rows with ``status_code`` = INVALID and the reason."""
    plan = Plan.from_payload(payload)
    spec = plan.spec
    rows, scenarios, slots = [], [], []
    for r in plan.batch_runs(b):
        values, seed = plan.draws(r)
        row = {"run": r, "seed": seed, **values}
        try:
            scenarios.append(plan.scenario(values, seed))
            slots.append(len(rows))
        except ScenarioError as e:
            row.update(ok=False, status_code=INVALID, status_time=float("nan"),
                       status_message=f"invalid variant: {e}")
            row.update({m.name: float("nan") for m in spec.metrics})
        rows.append(row)
    if scenarios:
        res = simulate_batch(scenarios, [m.metric() for m in spec.metrics], threads=threads)
        for k, slot in enumerate(slots):
            rep = res.report(k)
            rows[slot].update({m.name: float(x) for m, x in zip(spec.metrics, res.metrics[k])})
            rows[slot].update(ok=rep["ok"], status_code=rep["code"],
                              status_time=rep.get("time", float("nan")),
                              status_message=rep["message"])
    for p in spec.parameters:
        if not p.numeric:
            for row in rows:
                row[p.column] = json.dumps(row[p.column])
    return pa.Table.from_pylist(rows, schema=plan.schema())


# ------------------------------------------------------------------------------ the sweep

def _write(table: pa.Table, path: Path) -> None:
    with atomic_path(path) as tmp:
        pq.write_table(table, tmp)


class Output:
    """The output directory of a sweep: manifest, one file per finished batch, the table."""

    def __init__(self, root: Path, plan: Plan):
        self.root, self.plan = Path(root), plan
        self.batches = self.root / "batches"
        self.manifest = self.root / "sweep.json"
        self.table = self.root / "runs.parquet"

    def batch_file(self, b: int) -> Path:
        return self.batches / f"batch-{b:06d}.parquet"

    def prepare(self, resume: bool) -> list[int]:
        """Check the directory against the plan; the batches still to run."""
        digest = self.plan.digest()
        if self.manifest.exists():
            old = json.loads(self.manifest.read_text())
            if not resume:
                raise SweepError(f"{self.root}: already holds a sweep; pass --resume to "
                                 f"continue it or choose another --out")
            if old.get("digest") != digest:
                raise SweepError(f"{self.root}: holds a different sweep (spec, base scenario, "
                                 f"batch size or version changed); choose another --out")
        self.batches.mkdir(parents=True, exist_ok=True)
        remove_partial(self.root)   # what a killed sweep was writing
        with atomic_path(self.manifest) as tmp:
            tmp.write_text(json.dumps({"digest": digest, "n_runs": self.plan.n_runs,
                                       "n_batches": self.plan.n_batches, **self.plan.payload()},
                                      indent=2, default=float))
        return [b for b in range(self.plan.n_batches) if not self.batch_file(b).exists()]

    def assemble(self) -> pa.Table:
        """The table of every run from the batch files, in run order, written once."""
        # The dataset reader skips names starting with "." (the partials of atomic_path).
        table = pq.read_table(self.batches).sort_by("run")
        runs = table.column("run").to_numpy()
        if not np.array_equal(runs, np.arange(self.plan.n_runs)):
            raise SweepError(f"{self.batches}: batch files do not hold runs "
                             f"0..{self.plan.n_runs - 1} exactly once")
        _write(table, self.table)
        return table


def run_sweep(plan: Plan, out_dir: Path, scheduler: Optional[str] = None, resume: bool = False,
              progress: Optional[Callable[[int], None]] = None) -> pa.Table:
    """Run every batch not yet written, locally or on the Dask cluster at ``scheduler``;
    ``progress`` gets the number of runs finished so far. Returns the table of all runs."""
    client = _connect(scheduler) if scheduler else None   # before anything is written
    try:
        out = Output(out_dir, plan)
        todo = out.prepare(resume)
        done = plan.n_runs - sum(len(plan.batch_runs(b)) for b in todo)
        if progress:
            progress(done)
        results = _dask(client, plan, todo) if client else _local(plan, todo)
        try:
            for b, table in results:
                _write(table, out.batch_file(b))
                done += table.num_rows
                if progress:
                    progress(done)
        finally:   # on Ctrl-C too: stop the executor now
            results.close()
        return out.assemble()
    finally:
        if client:
            client.close()


def _local(plan, todo):
    """Batches in order, two in flight: while one is in its compiled call (every core, GIL
    released), the next one's variants are validated and assembled."""
    payload = plan.payload()
    pool = ThreadPoolExecutor(2)
    pending = deque()
    try:
        for b in todo:
            pending.append((b, pool.submit(run_batch, payload, b)))
            if len(pending) == 2:
                b0, fut = pending.popleft()
                yield b0, fut.result()
        while pending:
            b0, fut = pending.popleft()
            yield b0, fut.result()
    finally:   # interrupted: do not start the batches still queued
        pool.shutdown(wait=True, cancel_futures=True)


def _connect(address: str):
    try:
        from dask.distributed import Client  # noqa: PLC0415 (optional dependency)
    except ImportError:
        raise SweepError("--scheduler needs dask.distributed: "
                         "pip install 'cooplift[dask]'") from None
    try:
        return Client(address, timeout="30s")
    except (OSError, ValueError, TypeError) as e:   # unreachable, or not an address
        raise SweepError(f"--scheduler {address}: {e}") from None


def _dask(client, plan, todo):
    from dask.distributed import as_completed  # noqa: PLC0415 (optional dependency)

    payload, digest = plan.payload(), plan.digest()
    # Named, pure tasks: a batch lost with a dying worker is recomputed elsewhere.
    futures = {client.submit(run_batch, payload, b, pure=False, retries=3,
                             key=f"cooplift-batch-{digest[:16]}-{b}"): b
               for b in todo}
    for fut in as_completed(futures):
        try:
            table = fut.result()
        except Exception as e:   # e.g. KilledWorker: the task took down workers 3 times
            raise SweepError(f"--scheduler: batch {futures[fut]} failed on the cluster "
                             f"({type(e).__name__}: {e}); the finished batches are kept "
                             f"(--resume)") from None
        yield futures[fut], table
