"""Exports of a trajectory to the tools people already use: pandas and Parquet, xarray and
NetCDF, MATLAB ``.mat``, CSV, and MCAP with ROS 2 messages (export_mcap.py).

Every signal keeps its registry name (signals.py) and unit. Per-agent signals have the
dimensions (time, agent, ...), team signals (time, ...); the trailing dimensions are
``axis`` (x, y, z) for 3-vectors, ``row`` and ``axis`` for the 3x3 blocks (a matrix's rows,
or a value and its two time derivatives), and a named dimension for the others (below).
Agents are numbered from 1, as in the thesis and in the scenario's links. pandas, xarray
and the MCAP writer are imported only when an export needs them.
"""

from __future__ import annotations

import itertools
import json
from pathlib import Path

import numpy as np

from . import signals as registry
from .atomic import atomic_path

FORMATS = {"mcap": ".mcap", "parquet": ".parquet", "netcdf": ".nc", "mat": ".mat",
           "csv": ".csv"}
AXES = ("x", "y", "z")
#: The trailing dimensions of the signals that are neither scalars, 3-vectors nor 3x3 blocks.
NAMED_DIMS = {
    "q": ("coordinate", ("x_c", "y_c", "z_c", "phi", "theta", "psi", "eta_1", "eta_2")),
    "q_rate": ("coordinate", ("x_c", "y_c", "z_c", "phi", "theta", "psi", "eta_1", "eta_2")),
    "joint_angles": ("joint", ("eta_1", "eta_2")),
    "cos_tilt": ("angle", ("phi", "theta")),
    "q_c": ("quaternion", ("q0", "q1", "q2", "q3")),
}


def trailing_dims(name: str) -> list[tuple[str, tuple]]:
    """(dimension, coordinates) of a signal after time (and agent)."""
    size = registry.info(name).size
    if name in NAMED_DIMS:
        return [NAMED_DIMS[name]]
    if size == 1:
        return []
    if size == 3:
        return [("axis", AXES)]
    if size == 9:
        return [("row", (0, 1, 2)), ("axis", AXES)]
    return [(f"{name}_component", tuple(range(size)))]


def dims(traj, name: str) -> tuple[str, ...]:
    """The dimension names of ``traj[name]``, e.g. ("time", "agent", "axis")."""
    agent = ("agent",) if name in registry.AGENT_NAMES else ()
    return ("time", *agent, *(d for d, _ in trailing_dims(name)))


def _components(name: str) -> list[str]:
    """Labels of the components of one sample: "x", "0.y", "phi", or "" for a scalar."""
    coords = [c for _, c in trailing_dims(name)]
    if not coords:
        return [""]
    return [".".join(map(str, combo)) for combo in itertools.product(*coords)]


# ----------------------------------------------------------------------------- pandas

def scalar_series(traj):
    """Each scalar component of each signal: (column name such as ``f[2].y``, signal, agent
    from 1 or None, component label, unit, values (K,)), the columns of the wide table."""
    for name, arr in traj.signals.items():
        unit, labels = registry.info(name).unit, _components(name)
        agents = range(1, arr.shape[1] + 1) if name in registry.AGENT_NAMES else [None]
        flat = arr.reshape(arr.shape[0], len(agents), len(labels))
        for i, agent in enumerate(agents):
            for j, comp in enumerate(labels):
                col = name + (f"[{agent}]" if agent else "") + (f".{comp}" if comp else "")
                yield col, name, agent, comp, unit, flat[:, i, j]

def to_pandas(traj, form: str = "wide"):
    """The signals as a pandas DataFrame, units in ``df.attrs["units"]``.

    ``wide``: one row per output time, a column ``t`` (s) and one per scalar component, named
    ``f[2].y`` (agent 2's contact force, y), ``x_c.z``, ``thrust[1]``, ``R[3].0.x``.
    ``long`` (tidy): columns t, signal, agent (1.., missing for team signals), component,
    value, unit; one row per time and scalar component."""
    import pandas as pd  # noqa: PLC0415

    if form not in ("wide", "long"):
        raise ValueError(f"form: 'wide' or 'long', got {form!r}")
    columns, units = {"t": traj.t}, {"t": "s"}
    rows = list(scalar_series(traj))
    for col, _, _, _, unit, values in rows:
        columns[col], units[col] = values, unit
    if form == "wide":
        df = pd.DataFrame(columns)
        df.attrs["units"] = units
    else:
        K = traj.t.size
        df = pd.DataFrame({
            "t": np.tile(traj.t, len(rows)),
            "signal": pd.Categorical(np.repeat([r[1] for r in rows], K)),
            "agent": pd.array(np.repeat([r[2] for r in rows], K), dtype="Int64"),
            "component": pd.Categorical(np.repeat([r[3] for r in rows], K)),
            "value": np.concatenate([r[5] for r in rows]) if rows else np.empty(0),
            "unit": pd.Categorical(np.repeat([r[4] for r in rows], K)),
        })
        df.attrs["units"] = {name: registry.info(name).unit for name in traj.signals}
    df.attrs["scenario"] = traj.meta.get("scenario", {}).get("name", "unnamed")
    return df


def write_parquet(traj, path) -> Path:
    """The wide table of :func:`to_pandas` as Parquet; each column's unit is also in its
    Arrow field metadata (``unit``), for readers other than pandas."""
    import pyarrow as pa  # noqa: PLC0415
    import pyarrow.parquet as pq  # noqa: PLC0415

    df = to_pandas(traj, "wide")
    table = pa.Table.from_pandas(df, preserve_index=False)
    units = df.attrs["units"]
    schema = pa.schema([f.with_metadata({"unit": units[f.name]}) for f in table.schema],
                       metadata=table.schema.metadata)
    path = Path(path)
    with atomic_path(path) as tmp:
        pq.write_table(table.cast(schema), tmp)
    return path


# ----------------------------------------------------------------------------- xarray
def _meta_attrs(traj) -> dict:
    """The run's metadata as JSON strings (NetCDF attributes hold text and numbers)."""
    from .trajectory import _jsonable  # noqa: PLC0415

    meta = {**traj.meta, "layout": traj.layout.spec() if traj.layout else None}
    return {k: json.dumps(v, default=_jsonable) for k, v in meta.items()}


def to_xarray(traj):
    """The signals as an xarray Dataset: dimensions time, agent, axis (and row, coordinate,
    ...), each variable with its ``units`` and ``long_name``; the scenario and the rest of
    the metadata as JSON text attributes; the state vector as ``states`` (time, state)."""
    import xarray as xr  # noqa: PLC0415

    coords = {"time": ("time", traj.t, {"units": "s"}),
              "agent": ("agent", np.arange(1, traj.n_agents + 1))}
    data = {}
    for name, arr in traj.signals.items():
        sig = registry.info(name)
        for d, c in trailing_dims(name):
            coords.setdefault(d, (d, list(c)))
        data[name] = (dims(traj, name), arr, {"units": sig.unit, "long_name": sig.description})
    if traj.layout is not None:
        coords["state"] = ("state", traj.layout.labels())
    data["states"] = (("time", "state"), traj.states, {"long_name": "the state vector"})
    return xr.Dataset(data, coords=coords,
                      attrs={"title": traj.meta.get("scenario", {}).get("name", "unnamed"),
                             **_meta_attrs(traj)})


def write_netcdf(traj, path) -> Path:
    """:func:`to_xarray` as NetCDF 3 (xarray's scipy engine: no HDF5 library needed; read by
    MATLAB's ``ncread``, ParaView, ncdump and ``xarray.open_dataset``)."""
    path = Path(path)
    ds = to_xarray(traj)
    with atomic_path(path) as tmp:
        ds.to_netcdf(tmp, engine="scipy", format="NETCDF3_64BIT")
    return path


# ----------------------------------------------------------------------------- MATLAB
def write_mat(traj, path) -> Path:
    """MATLAB ``.mat`` (scipy.io.savemat, format 5): ``t`` (s), a struct per signal with
    ``value`` (time x agent x ..., as :func:`dims`), ``unit``, ``dims`` and ``description``,
    ``states``, and ``meta`` (a struct of JSON strings, ``jsondecode`` in MATLAB)."""
    from scipy.io import savemat  # noqa: PLC0415

    doc = {"t": traj.t, "states": traj.states, "meta": _meta_attrs(traj)}
    for name, arr in traj.signals.items():
        sig = registry.info(name)
        doc[name] = {"value": arr, "unit": sig.unit, "dims": " x ".join(dims(traj, name)),
                     "description": sig.description}
    path = Path(path)
    with atomic_path(path) as tmp:
        savemat(tmp, doc, oned_as="column", do_compression=True, long_field_names=True)
    return path


# ----------------------------------------------------------------------------- all formats
def export(traj, fmt: str, path) -> Path:
    """Write ``traj`` in format ``fmt`` (a key of :data:`FORMATS`) to ``path``."""
    if fmt == "mcap":
        from .export_mcap import write_mcap  # noqa: PLC0415

        return write_mcap(traj, path)
    writers = {"parquet": write_parquet, "netcdf": write_netcdf, "mat": write_mat,
               "csv": lambda tr, p: tr.to_csv(p)}
    if fmt not in writers:
        raise ValueError(f"unknown format '{fmt}'; formats: {', '.join(FORMATS)}")
    return writers[fmt](traj, path)
