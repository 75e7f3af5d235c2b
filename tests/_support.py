"""Helpers shared by tests."""

import numpy as np

import cooplift as cl


def constant_setpoints(sc, v_d=(5.0, 0.0, 0.0)):
    """A variant with constant v^d and setpoints: the setting of Theorem 3.1 / 4.1 / 4.2."""
    squeeze = {f"agents[{i}].squeeze": [{"value": a.squeeze[0].value}] if a.squeeze else []
               for i, a in enumerate(sc.agents)}
    return cl.variant(sc, {"control.velocity": [{"value": list(v_d)}],
                           "control.setpoint_shape": [{"value": [1.0, 0.0, 0.0]}], **squeeze})


def max_rel_increase(V):
    """Largest increase of a series between samples, relative to its initial value."""
    return float(np.diff(V).max() / V[0])
