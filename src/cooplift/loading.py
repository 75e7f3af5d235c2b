"""Loading scenarios: built-in names and TOML files, ``extends`` chains, overrides by path.

Everything here works on documents (dicts) until :func:`from_dict` validates one with the
schema (schema/); errors name the file and the field on one line (:class:`ScenarioError`).
"""

from __future__ import annotations

import copy
import json
import re
import sys
from importlib import resources
from pathlib import Path

from pydantic import ValidationError

from .schema import EXCLUDES, Scenario, ScenarioError

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

def format_error(err: ValidationError, source: str, what: str = "scenario") -> str:
    """pydantic's first error as one line, ``source: field.path: rule``."""
    e = err.errors()[0]
    # a key that is not a plain name (an unknown key can be any string) is quoted, so the
    # message stays on one line; validator wrappers and union tags ("as-...") are no keys
    loc = ".".join(str(p) if re.fullmatch(r"[\w-]+", str(p)) else json.dumps(str(p))
                   for p in e["loc"] if not str(p).startswith(("function-", "as-")))
    msg = " ".join(e["msg"].removeprefix("Value error, ").split())
    if e["type"] == "extra_forbidden":
        msg = "unknown key"
    if e["type"] == "finite_number":
        msg = f"must be a finite number, got {e['input']}"
    if re.match(r"[\w.-]+: ", msg):   # a cross-field rule names its field: join the paths
        return f"{source}: {loc + '.' if loc else ''}{msg}"
    return f"{source}: {loc or what}: {msg}"


def from_dict(data: dict, source: str = "scenario") -> Scenario:
    """Validate a scenario document; raises :class:`ScenarioError` naming the field."""
    try:
        return Scenario.model_validate(data)
    except ValidationError as err:
        raise ScenarioError(format_error(err, source)) from None
    except ScenarioError:
        raise
    except ValueError as err:  # raised by cross-field checks outside pydantic's wrapping
        raise ScenarioError(f"{source}: {err}") from None


def builtin_names() -> list[str]:
    """Names of the built-in scenarios, e.g. ``thesis/3.2.2``."""
    root = resources.files("cooplift") / "scenarios"
    names = []
    for path in sorted(Path(str(root)).rglob("*.toml")):
        names.append(path.relative_to(Path(str(root))).with_suffix("").as_posix())
    return names


def _resolve(name_or_path: str | Path) -> Path:
    p = Path(name_or_path)
    if p.suffix == ".toml" or p.exists():
        if not p.is_file():
            raise ScenarioError(f"{p}: no such scenario file")
        return p
    builtin = Path(str(resources.files("cooplift") / "scenarios")) / f"{name_or_path}.toml"
    if not builtin.is_file():
        raise ScenarioError(
            f"{name_or_path}: no such built-in scenario (see `cooplift list`) or file")
    return builtin


def read_document(name_or_path: str | Path, _chain: tuple = ()) -> tuple[dict, str]:
    """The raw TOML document of a scenario and the name to report errors under.

    ``extends = "thesis/5.5.3-a"`` starts from another scenario: its tables are merged key by
    key, any other value (lists such as ``agents`` or ``claims`` included) replaced, and where
    a table holds alternatives (a graph's edges, adjacency or Laplacian) the child's choice
    replaces the parent's (schema.EXCLUDES).
    """
    path = _resolve(name_or_path)
    try:
        data = tomllib.loads(path.read_text())
    except tomllib.TOMLDecodeError as err:
        raise ScenarioError(f"{name_or_path}: malformed TOML: {err}") from None
    except UnicodeDecodeError:
        raise ScenarioError(f"{name_or_path}: not a UTF-8 text file") from None
    base = data.pop("extends", None)
    if base is not None:
        if not isinstance(base, str):
            raise ScenarioError(f"{name_or_path}: extends: must be a scenario name or file")
        if str(base) in _chain or str(base) == str(name_or_path):
            raise ScenarioError(f"{name_or_path}: extends: cycle through {base}")
        parent, _ = read_document(base, _chain + (str(name_or_path),))
        data = _merge(parent, data)
    return data, str(name_or_path)


def _merge(base: dict, top: dict, path: str = "") -> dict:
    """``top`` over ``base``: tables merged key by key, other values replaced; a key of
    ``top`` that excludes others (schema.EXCLUDES) drops theirs from ``base``."""
    out = copy.deepcopy(base)
    for k in top:
        for gone in EXCLUDES.get(path, {}).get(k, ()):
            if gone not in top:
                out.pop(gone, None)
    for k, v in top.items():
        sub = f"{path}.{k}" if path else k
        out[k] = (_merge(out[k], v, sub) if isinstance(v, dict) and isinstance(out.get(k), dict)
                  else v)
    return out


def load_scenario(name_or_path: str | Path, overrides: dict | None = None) -> Scenario:
    """A built-in scenario by name (``"thesis/3.2.2"``) or a TOML file, validated.

    ``overrides`` maps paths such as ``"attitude.form"`` or ``"agents[*].mass"`` to values.
    """
    data, source = read_document(name_or_path)
    return from_dict(apply_overrides(data, overrides or {}), source)


def variant(sc: Scenario, overrides: dict) -> Scenario:
    """A copy of ``sc`` with parameters changed by path (see :func:`apply_overrides`)."""
    data = sc.model_dump(exclude_unset=True)
    return from_dict(apply_overrides(data, overrides), sc.name)


_STEP = re.compile(r"([A-Za-z_][A-Za-z_0-9]*)(?:\[(\*|\d+)\])?$")


def apply_overrides(data: dict, overrides: dict) -> dict:
    """Set values in a scenario document by path: ``a.b``, ``agents[0].mass``, ``agents[*].x``.

    ``data`` is left as it is: the containers along each path are copied and the rest is
    shared with it (a sweep derives thousands of variants from one document).
    """
    data = dict(data)
    for path, value in overrides.items():
        targets = [data]
        steps = path.split(".")
        for depth, step in enumerate(steps):
            m = _STEP.match(step)
            if not m:
                raise ScenarioError(f"override {path}: malformed path step '{step}'")
            key, index = m.groups()
            last = depth == len(steps) - 1
            nxt = []
            for t in targets:
                if index is None:
                    if last:
                        table = ".".join(_STEP.match(x).group(1) for x in steps[:-1])
                        for gone in EXCLUDES.get(table, {}).get(key, ()):
                            t.pop(gone, None)   # the choice replaces its alternatives
                        t[key] = copy.deepcopy(value)
                    else:
                        sub = t.get(key, {})
                        if not isinstance(sub, dict):
                            raise ScenarioError(f"override {path}: '{key}' is not a table")
                        t[key] = dict(sub)
                        nxt.append(t[key])
                    continue
                seq = t.get(key)
                if not isinstance(seq, list):
                    raise ScenarioError(f"override {path}: '{key}' is not a list")
                seq = t[key] = list(seq)
                idx = range(len(seq)) if index == "*" else [int(index)]
                for j in idx:
                    if j >= len(seq):
                        raise ScenarioError(f"override {path}: index {j} out of range")
                    if last:
                        seq[j] = copy.deepcopy(value)
                    elif not isinstance(seq[j], dict):
                        raise ScenarioError(f"override {path}: '{key}[{j}]' is not a table")
                    else:
                        seq[j] = dict(seq[j])
                        nxt.append(seq[j])
            targets = nxt
    return data


