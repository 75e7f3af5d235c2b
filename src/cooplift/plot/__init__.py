"""Figures: one per thesis figure number, drawn from a Trajectory (matplotlib, Agg).

Loaded on first use, so that importing ``cooplift.plot.drawer`` does not import matplotlib."""

__all__ = ["FIGURES", "figure", "save_figures"]


def __getattr__(name):
    if name in __all__:
        from . import figures  # noqa: PLC0415

        return getattr(figures, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
