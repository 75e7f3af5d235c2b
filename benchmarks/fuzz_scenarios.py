"""Fuzzing `cooplift run` at scale: scenario documents mutated from the shipped ones, each run
through the command line in this process, and the outcomes counted.

    python benchmarks/fuzz_scenarios.py [--documents 10000] [--seed 0]

Each document is a built-in scenario changed by one to four seeded mutations: a number made
non-finite, out of range or perturbed, a value of the wrong type, a list one longer or shorter,
a key deleted, an unknown key added, a choice switched to another valid one; a quarter are
``extends`` chains (a file extending a built-in scenario or another generated file, with some
of the tables restated and mutated). Every run is cut to ``t_final`` = 2 s and draws no
figures (all but 2 %), so that the documents that are accepted and run are cheap.

An outcome is one of: refused (exit 2, one line "error: ...", no output folder), completed
(exit 0, every logged signal finite or, where it does not apply to the structure, NaN
throughout), failed with a reason (exit 1, "run stopped at t = ... s: <signal> ...", the
trajectory before it kept and finite). Anything else is a bug and is printed: a traceback, a
refusal on more than one line, a half-written output, a silent NaN.
"""

from __future__ import annotations

import argparse
import collections
import copy
import functools
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import tomli_w
import typer.testing
from typer.testing import CliRunner

from cooplift.assembly import structure
from cooplift.cli import COMPILING, app
from cooplift.loading import builtin_names, load_scenario, read_document
from cooplift.trajectory import Trajectory

CHOICES = ["pd", "ideal", "geometric", "known", "adaptive", "consensus", "attitude", "linear",
           "cubic", "power", "none", "rk4", "rk8", "dopri5", "exact", "zero", "printed",
           "corrected", "norm", "projection", "proof", "levant", "point", "rigid", "ramp",
           "const", "decay", "sin"]
WRONG_TYPES = ["x", True, [1.0, 2.0], {"a": 1.0}, "", -1]
T_FINAL = 2.0
KINDS = ("non-finite", "range", "perturb", "type", "length", "delete", "extra", "choice")


def _paths(doc, prefix=()):
    items = doc.items() if isinstance(doc, dict) else enumerate(doc) if isinstance(doc, list) \
        else ()
    for k, v in items:
        yield prefix + (k,), v
        yield from _paths(v, prefix + (k,))


def _parent(doc, path):
    for k in path[:-1]:
        doc = doc[k]
    return doc


def _number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _mutate(rng, doc, kinds=KINDS) -> str:
    """Apply one mutation of one of ``kinds`` in place; returns its kind."""
    paths = list(_paths(doc))
    kind = str(rng.choice(kinds))
    pick = {"non-finite": _number, "range": _number, "perturb": _number,
            "type": lambda v: not isinstance(v, (dict, list)), "length": lambda v:
            isinstance(v, list) and v, "delete": None, "extra": None,
            "choice": lambda v: isinstance(v, str)}[kind]
    if kind == "extra":
        tables = [p for p, v in paths if isinstance(v, dict)]
        target = _parent(doc, tables[rng.integers(len(tables))] + ("",)) if tables else doc
        target[f"unknown_{rng.integers(100)}"] = 1.0
        return kind
    if kind == "delete":
        keys = [p for p, _ in paths if isinstance(p[-1], str)]
        if keys:
            p = keys[rng.integers(len(keys))]
            del _parent(doc, p)[p[-1]]
        return kind
    hits = [p for p, v in paths if pick(v)]
    if not hits:
        return "none"
    p = hits[rng.integers(len(hits))]
    parent, v = _parent(doc, p), _parent(doc, p)[p[-1]]
    if kind == "non-finite":
        parent[p[-1]] = float(rng.choice([np.nan, np.inf, -np.inf]))
    elif kind == "range":
        parent[p[-1]] = float(rng.choice([0.0, -1.0, -abs(v) - 1.0, 1e300, -1e300, 1e-300,
                                          v * 10.0 ** rng.uniform(-4, 4)]))
    elif kind == "perturb":
        parent[p[-1]] = v * float(rng.uniform(0.5, 1.5)) if isinstance(v, float) else v + 1
    elif kind == "type":
        parent[p[-1]] = copy.deepcopy(WRONG_TYPES[rng.integers(len(WRONG_TYPES))])
    elif kind == "length":
        if rng.random() < 0.5:
            v.pop(int(rng.integers(len(v))))
        else:
            v.append(copy.deepcopy(v[int(rng.integers(len(v)))]))
    else:
        parent[p[-1]] = str(rng.choice(CHOICES))
    return kind


def document(rng, docs: dict, generated: list[Path], kinds=KINDS) -> tuple[dict, list[str]]:
    """A mutated document and the kinds of its mutations."""
    name = sorted(docs)[rng.integers(len(docs))]
    done = []
    if rng.random() < 0.25:   # an extends chain, restating a table or two of its parent
        parent = str(generated[rng.integers(len(generated))]) if generated and \
            rng.random() < 0.4 else name
        doc = {k: copy.deepcopy(docs[name][k]) for k in rng.choice(
            sorted(docs[name]), size=min(2, len(docs[name])), replace=False)}
        doc["extends"] = parent
        done.append("extends")
    else:
        doc = copy.deepcopy(docs[name])
    for _ in range(1 + min(3, rng.geometric(0.5) - 1)):
        done.append(_mutate(rng, doc, kinds))
    sim = doc.setdefault("simulation", {})
    t = sim.get("t_final", np.inf) if isinstance(sim, dict) else None
    if _number(t) and np.isfinite(t) or t == np.inf:   # a short run; a mutated value stays
        sim["t_final"] = min(t, T_FINAL)
    if rng.random() > 0.02:
        doc["figures"] = []
    return doc, done


def _finite_where_logged(traj) -> bool:
    """States finite; each signal finite throughout, or NaN throughout (not of this structure)."""
    if not np.all(np.isfinite(traj.states)):
        return False
    for v in traj.signals.values():
        bad = ~np.isfinite(v)
        if bad.any() and not bad.all():
            return False
    return True


def outcome(runner, path: Path, out: Path) -> tuple[str, str]:
    """(outcome, detail) of `cooplift run path --out out`, in process."""
    r = runner.invoke(app, ["run", str(path), "--out", str(out)])
    if r.exception is not None and not isinstance(r.exception, SystemExit):
        import traceback
        return "traceback", "".join(traceback.format_exception(r.exception))[-2000:]
    lines = [ln for ln in r.stderr.splitlines() if ln.strip() and COMPILING not in ln
             and not ln.startswith("warning: ")]
    if r.exit_code == 2:
        ok = len(lines) == 1 and lines[0].startswith("error: ") and not out.exists()
        return ("refused", lines[0]) if ok else ("bad refusal", r.stderr)
    if r.exit_code not in (0, 1):
        return "bad exit", f"{r.exit_code}: {r.stderr}"
    try:
        traj = Trajectory.load(out / "trajectory.npz")
    except Exception as e:   # noqa: BLE001 (a missing or half-written output is the finding)
        return "bad output", repr(e)
    if r.exit_code == 0:
        if not _finite_where_logged(traj):
            return "silent NaN", str(path)
        return ("completed", "") if not lines else ("bad stderr", r.stderr)
    if not np.all(np.isfinite(traj.states)):
        return "non-finite kept state", str(path)
    ok = len(lines) == 1 and lines[0].startswith("error: run stopped at t = ")
    return ("failed with a reason", lines[0]) if ok else ("bad failure", r.stderr)


def new_structure(path: Path, structures) -> bool:
    """Whether the document at ``path`` loads into a kernel structure (assembly.structure)
    outside ``structures``: running it would compile a kernel of its own."""
    try:
        return structure(load_scenario(path)) not in structures
    except Exception:   # refused, or a bug: the run shows which, compiling nothing
        return False


def fuzz(n: int, seed: int, root: Path, progress=None, kinds=KINDS, structures=None):
    """Counts of the outcomes of n documents, and the bugs: (file, mutations, outcome,
    detail). With ``structures`` (a set of assembly.structure keys) a document of another
    structure is counted "new structure, not run" instead of compiling its kernel."""
    rng = np.random.default_rng(seed)
    docs = {name: read_document(name)[0] for name in builtin_names()}
    runner, counts, generated, bugs = CliRunner(), collections.Counter(), [], []
    for k in range(n):
        doc, done = document(rng, docs, generated, kinds)
        f = root / f"doc{k}.toml"
        try:
            f.write_text(tomli_w.dumps(doc))
        except TypeError:   # nothing TOML cannot write is drawn; count it if it ever is
            counts["not writable as TOML"] += 1
            continue
        generated.append(f)
        if structures is not None and new_structure(f, structures):
            counts["new structure, not run"] += 1
            continue
        what, detail = outcome(runner, f, root / f"out{k}")
        counts[what] += 1
        if what not in ("refused", "completed", "failed with a reason"):
            bugs.append((f, done, what, detail))
        if progress:
            progress(k + 1, counts)
    return counts, bugs


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--documents", type=int, default=10_000)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--keep", type=Path, help="copy the documents that found a bug here")
    a = ap.parse_args(argv)
    # typer's CliRunner builds the click command anew on each invoke (about 50 ms, more than
    # refusing a document takes): build it once (the test suite does so too, conftest.py)
    typer.testing._get_command = functools.cache(typer.testing._get_command)
    t0 = time.perf_counter()

    def progress(k, counts):
        if k % 250 == 0:
            print(f"  {k}/{a.documents} documents, {time.perf_counter() - t0:.0f} s: "
                  + ", ".join(f"{v} {w}" for w, v in counts.most_common()), file=sys.stderr)

    with tempfile.TemporaryDirectory() as tmp:
        counts, bugs = fuzz(a.documents, a.seed, Path(tmp), progress)
        for f, kinds, what, detail in bugs[:20]:
            print(f"--- {f.name}: {what} ({', '.join(kinds)}):\n{detail}\n")
        if a.keep and bugs:
            a.keep.mkdir(parents=True, exist_ok=True)
            for f, *_ in bugs:
                (a.keep / f.name).write_text(f.read_text())
    wall = time.perf_counter() - t0
    print(f"\n{a.documents} documents (seed {a.seed}) in {wall:.0f} s\n")
    print("| outcome | documents |\n|---|---|")
    for what in ("refused", "completed", "failed with a reason"):
        print(f"| {what} | {counts.pop(what, 0)} |")
    for what, v in counts.most_common():
        print(f"| **{what}** | {v} |")
    return 1 if bugs else 0


if __name__ == "__main__":
    sys.exit(main())
