"""Figures: one per thesis figure number, drawn from a Trajectory (matplotlib, Agg)."""

from .figures import FIGURES, figure, save_figures

__all__ = ["FIGURES", "figure", "save_figures"]
