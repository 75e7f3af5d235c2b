"""Domain randomization: parameters drawn at each reset from a spec in the form of a sweep's
``[[parameters]]`` (sweep.Parameter: a path, and a grid or a distribution).

A grid parameter is drawn uniformly among its values; a distribution as in a sweep. The
draws come from the generator the environment was reset with, in the spec's order, so that a
seeded reset draws the same parameters. Each spec also draws ``simulation.seed``, so that the
scenario's random sequences (turbulence, sensor noise) change from episode to episode too.
"""

from __future__ import annotations

from typing import Any, Optional

import numpy as np
from pydantic import ValidationError

from ..loading import apply_overrides, format_error, from_dict
from ..schema import Scenario, ScenarioError
from ..sweep import Parameter


class Randomizer:
    """A randomization spec checked against a base scenario document ``doc``.

    ``spec`` is a list of parameter tables (or ``{"parameters": [...]}``, a sweep spec's
    table). Each path is checked as a sweep checks it: by building the base with the
    parameter's example value."""

    def __init__(self, spec: Any, doc: dict, source: str):
        if isinstance(spec, dict):
            spec = spec.get("parameters", [spec] if "path" in spec else [])
        if not spec:
            raise ValueError("randomize: names no parameter (give a list of tables with a "
                             "path and a grid or a distribution, as in a sweep spec)")
        self.parameters = []
        for k, table in enumerate(spec):
            try:
                p = table if isinstance(table, Parameter) else Parameter.model_validate(table)
            except ValidationError as e:
                raise ValueError(format_error(e, f"randomize.{k}", "spec")) from None
            try:
                from_dict(apply_overrides(doc, {q: p.example() for q in p.paths}), source)
            except ScenarioError as e:
                raise ValueError(f"randomize.{k}.path: {p.paths}: {e}") from None
            self.parameters.append(p)
        self.doc, self.source = doc, source

    def draw(self, rng: np.random.Generator) -> tuple[Scenario, dict]:
        """A scenario with freshly drawn parameters, and the drawn values by column name
        (with the drawn ``simulation.seed``: the values rebuild the episode's scenario)."""
        values = {}
        for p in self.parameters:
            values[p.column] = (p.values[int(rng.integers(len(p.values)))]
                                if p.grid is not None else p.draw(rng))
        overrides = {q: values[p.column] for p in self.parameters for q in p.paths}
        overrides["simulation.seed"] = values["simulation.seed"] = int(rng.integers(2 ** 31))
        try:
            sc = from_dict(apply_overrides(self.doc, overrides), self.source)
        except ScenarioError as e:
            raise ValueError(f"randomize: the draw {values} is not a valid scenario: {e}") from None
        return sc, values


def randomizer(spec: Optional[Any], doc: dict, source: str) -> Optional[Randomizer]:
    return None if spec is None else Randomizer(spec, doc, source)
