"""Trajectory: time, states and every logged signal of a run, with save/load and export."""

from __future__ import annotations

import csv
import json
import zipfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from . import signals as registry
from .atomic import atomic_path, sigint_held
from .state import Layout


@dataclass
class Trajectory:
    """A run's output. ``traj["thrust"]`` is a signal by name: shape (K, N) or (K, N, 3) for
    per-agent signals, (K,) or (K, 3) for team signals; ``traj.t`` is the time (K,) in s."""

    t: np.ndarray
    states: np.ndarray
    signals: dict[str, np.ndarray]
    meta: dict = field(default_factory=dict)
    layout: Layout | None = None   # where each state is (state.py)

    def __getitem__(self, name: str) -> np.ndarray:
        try:
            return self.signals[name]
        except KeyError:
            raise KeyError(f"no signal '{name}'; signals: {', '.join(self.signals)}") from None

    def state(self, name: str) -> np.ndarray:
        """A state block by name (state.py): (K, N, size) per agent (size 1 dropped), (K, size)
        for the payload; e.g. ``traj.state("M_hat")``."""
        return self.layout.view(self.states, name)

    @property
    def n_agents(self) -> int:
        return self.signals["x"].shape[1]

    @property
    def ok(self) -> bool:
        return self.meta.get("status", {}).get("ok", True)

    def saturated_samples(self) -> np.ndarray:
        """Per agent, the number of logged rows at which its mixer saturated (signal
        ``rotor_sat`` > 0, models/rotors.SAT_*); zeros without rotors."""
        sat = self.signals.get("rotor_sat")
        if sat is None:
            return np.zeros(self.n_agents, dtype=int)
        return (np.nan_to_num(sat) > 0).sum(axis=0)

    def summary(self) -> dict:
        """Final values, claims checked, status and timing (the content of summary.json)."""
        from .analysis import check_claims  # noqa: PLC0415 (analysis reads trajectories)

        final = {k: np.asarray(v[-1]).tolist() for k, v in self.signals.items()}
        sc = self.meta.get("scenario", {})
        extra = {}
        # a failed run's last rows may be huge: their norms are inf, which is what they are
        with np.errstate(over="ignore", invalid="ignore"):
            if any(sc.get(k) for k in ("wind", "sensing", "limits", "faults")):
                from .analysis import robustness_metrics  # noqa: PLC0415
                extra["robustness"] = robustness_metrics(self)
            claims = check_claims(self)
        if self.layout is not None and "rotor_speed" in self.layout.slices():
            extra["rotors"] = {"saturated_samples": self.saturated_samples().tolist(),
                               "samples": int(self.t.size)}
        return {**extra,
            "scenario": self.meta.get("scenario", {}).get("name", "unnamed"),
            "status": self.meta.get("status", {}),
            "warnings": self.meta.get("warnings", []),
            "final": final,
            "claims": claims,
            "timing": self.meta.get("timing", {}),
        }

    # ------------------------------------------------------------------------- persistence
    def save(self, path: str | Path) -> Path:
        """Write ``.npz`` (t, states, one array per signal) with the metadata as JSON inside,
        under a temporary name renamed when complete; a Ctrl-C waits for the write to end."""
        path = Path(path)
        meta = {**self.meta, "layout": self.layout.spec() if self.layout else None}
        arrays = {"t": self.t, "states": self.states,
                  "meta": np.array(json.dumps(meta, default=_jsonable)), **self.signals}
        # zlib's fastest level: half the time of np.savez_compressed's for a file 1 % larger
        # (thesis/5.5.3-a: 0.50 s against 1.05 s, 14.3 MB against 14.2)
        with sigint_held(), atomic_path(path) as tmp, \
                zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED, compresslevel=1) as npz:
            for name, value in arrays.items():
                with npz.open(f"{name}.npy", "w", force_zip64=True) as member:
                    np.lib.format.write_array(member, np.asanyarray(value), allow_pickle=False)
        return path

    @classmethod
    def load(cls, path: str | Path) -> "Trajectory":
        with np.load(path) as data:
            meta = json.loads(str(data["meta"]))
            signals = {k: data[k] for k in data.files if k not in ("t", "states", "meta")}
            spec = meta.pop("layout", None)
            return cls(t=data["t"], states=data["states"], signals=signals, meta=meta,
                       layout=Layout(**spec) if spec else None)

    def to_csv(self, path: str | Path) -> Path:
        """One row per output time, one column per scalar component (``f[2].y``)."""
        from .export import scalar_series  # noqa: PLC0415 (export reads trajectories)

        path = Path(path)
        series = list(scalar_series(self))
        names, cols = ["t", *(s[0] for s in series)], [self.t, *(s[-1] for s in series)]
        with atomic_path(path) as tmp, open(tmp, "w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow(names)
            w.writerows(np.column_stack(cols).tolist())
        return path

    # ------------------------------------------------------------------------- exports
    def to_pandas(self, form: str = "wide"):
        """The signals as a pandas DataFrame, ``wide`` (a column per component, ``f[2].y``)
        or ``long`` (t, signal, agent, component, value, unit); units in ``df.attrs``
        (export.py)."""
        from .export import to_pandas  # noqa: PLC0415

        return to_pandas(self, form)

    def to_xarray(self):
        """The signals as an xarray Dataset with dimensions time, agent, axis, their units,
        and the scenario as an attribute (export.py)."""
        from .export import to_xarray  # noqa: PLC0415

        return to_xarray(self)

    def export(self, path: str | Path, fmt: str | None = None) -> Path:
        """Write the trajectory as mcap, parquet, netcdf, mat or csv (by default the format
        named by the suffix of ``path``: .mcap, .parquet, .nc, .mat, .csv)."""
        from .export import FORMATS, export  # noqa: PLC0415

        path = Path(path)
        if fmt is None:
            fmt = next((f for f, ext in FORMATS.items() if ext == path.suffix), path.suffix)
        return export(self, fmt, path)

    def view(self, path: str | Path | None = None, **options) -> Path:
        """Write the interactive 3D viewer (one offline HTML file, view.py) to ``path``
        (default: a temporary file) and return its path."""
        from .view import write_view  # noqa: PLC0415

        if path is None:
            import tempfile  # noqa: PLC0415

            path = Path(tempfile.mkdtemp(prefix="cooplift-view-")) / "view.html"
        return write_view(self, path, **options)


def _jsonable(o):
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, (np.floating, np.integer)):
        return o.item()
    raise TypeError(type(o))


def split_signals(S: np.ndarray, n: int) -> dict[str, np.ndarray]:
    """Named signal arrays from the signal rows S (K, n*NS_AGENT + NS_TEAM): views of S, no
    copies (registry in signals.py)."""
    K = S.shape[0]
    agents = S[:, :n * registry.NS_AGENT].reshape(K, n, registry.NS_AGENT)
    team = S[:, n * registry.NS_AGENT:]
    out = {}
    for sig in registry.AGENT_SIGNALS:
        o = registry.AGENT_OFFSET[sig.name]
        a = agents[:, :, o:o + sig.size]
        out[sig.name] = a[:, :, 0] if sig.size == 1 else (
            a.reshape(K, n, 3, 3) if sig.size == 9 else a)
    for sig in registry.TEAM_SIGNALS:
        o = registry.TEAM_OFFSET[sig.name]
        a = team[:, o:o + sig.size]
        out[sig.name] = a[:, 0] if sig.size == 1 else (a.reshape(K, 3, 3) if sig.size == 9 else a)
    return out

