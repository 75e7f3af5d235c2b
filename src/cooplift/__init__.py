"""cooplift: simulation and control of quadcopter teams that carry a payload together.

    import cooplift as cl
    sc = cl.load_scenario("thesis/3.2.2")
    traj = cl.simulate(sc)
    traj.summary()

The names below are imported when first used, so that ``import cooplift`` (and so the
command line's ``--help`` and ``list``) does not load numba and scipy.
"""

__version__ = "0.1.0"

import types as _types

from . import _jitcache

_jitcache.configure()

_LAZY = {"builtin_names": "loading", "from_dict": "loading", "load_scenario": "loading",
         "variant": "loading", "Scenario": "schema", "ScenarioError": "schema",
         "SimulationFailed": "simulate", "simulate": "simulate", "Trajectory": "trajectory",
         "linearize": "linear", "stability_region": "stability",
         # the learning environments need the envs extra: not in __all__, so that a star
         # import works without it
         "TransportEnv": "envs", "TransportParallelEnv": "envs", "TransportVectorEnv": "envs"}
__all__ = [*sorted(k for k, v in _LAZY.items() if v != "envs"), "__version__"]


def __getattr__(name):
    if name not in _LAZY:
        raise AttributeError(f"module 'cooplift' has no attribute '{name}'")
    from importlib import import_module  # noqa: PLC0415

    value = getattr(import_module(f".{_LAZY[name]}", __name__), name)
    globals()[name] = value
    return value


def __dir__():
    return sorted(set(globals()) | set(_LAZY))


class _Package(_types.ModuleType):
    """The package module: importing the submodule ``cooplift.simulate`` binds it on the
    package, which would hide the function ``cooplift.simulate``; the function keeps the
    name (``sys.modules["cooplift.simulate"]`` is the module)."""

    def __setattr__(self, name, value):
        if name == "simulate" and isinstance(value, _types.ModuleType):
            return
        super().__setattr__(name, value)


__import__("sys").modules[__name__].__class__ = _Package
