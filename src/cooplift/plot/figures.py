"""Thesis figures by number. Each is a small spec (which signal, which component, what to draw
beside it) interpreted by a few plot kinds, so adding a figure is one table row."""

from __future__ import annotations

import os
from pathlib import Path
from typing import NamedTuple, Optional

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from ..trajectory import signal_info  # noqa: E402

AXES = "xyz"


class Spec(NamedTuple):
    kind: str                        # agents | components | team | norm | estimates
    signal: str
    caption: str
    component: Optional[int] = None
    desired: Optional[str] = None    # signal drawn dashed beside the actual one
    ylabel: str = ""
    scale: float = 1.0               # e.g. rad -> deg


DEG = 180.0 / np.pi
FIGURES: dict[str, Spec] = {
    "3.1": Spec("agents", "euler", "Desired and actual roll angles", 0, "euler_des",
                "roll phi (deg)", DEG),
    "3.2": Spec("agents", "euler", "Desired and actual pitch angles", 1, "euler_des",
                "pitch theta (deg)", DEG),
    "3.3": Spec("agents", "thrust", "Thrusts of both agents (vertical part dashed)", None, None,
                "thrust T (N)"),
    "3.4": Spec("components", "v", "Linear velocities of the agents", None, "v_d",
                "velocity (m/s)"),
    "3.5": Spec("team", "v_c", "Linear velocity of the payload", None, "v_d", "velocity (m/s)"),
    "3.6": Spec("components", "f", "Contact forces", None, "f_d", "contact force (N)"),
}


def _agent_label(i):
    return f"agent {i + 1}"


def figure(traj, number: str):
    """The thesis figure ``number`` (e.g. "3.1") drawn from ``traj``; returns a Figure."""
    if number not in FIGURES:
        raise KeyError(f"no figure {number}; figures: {', '.join(FIGURES)}")
    spec = FIGURES[number]
    t = traj.t
    unit = signal_info(spec.signal).unit
    if spec.kind == "components":
        fig, axs = plt.subplots(3, 1, figsize=(7, 7), sharex=True)
        x = traj[spec.signal] * spec.scale
        des = traj[spec.desired] if spec.desired else None
        for j, ax in enumerate(axs):
            for i in range(traj.n_agents):
                line, = ax.plot(t, x[:, i, j], label=_agent_label(i))
                if des is not None and des.ndim == 3 and des.shape[1] == traj.n_agents:
                    ax.plot(t, des[:, i, j] * spec.scale, "--", color=line.get_color(),
                            label=f"{_agent_label(i)} desired")
            if des is not None and des.ndim == 3 and des.shape[1] == 3:  # team reference rows
                ax.plot(t, des[:, 0, j], "k--", label="desired")
            ax.set_ylabel(f"{AXES[j]} ({unit})")
            ax.grid(alpha=0.3)
        axs[0].legend(fontsize=8, ncol=2)
        axs[-1].set_xlabel("time (s)")
    else:
        fig, ax = plt.subplots(figsize=(7, 4))
        if spec.kind == "agents":
            x = traj[spec.signal]
            for i in range(traj.n_agents):
                xi = x[:, i] if spec.component is None else x[:, i, spec.component]
                line, = ax.plot(t, xi * spec.scale, label=_agent_label(i))
                if spec.desired:
                    d = traj[spec.desired][:, i, spec.component]
                    ax.plot(t, d * spec.scale, "--", color=line.get_color(),
                            label=f"{_agent_label(i)} desired")
                if spec.signal == "thrust":
                    ax.plot(t, traj["F"][:, i, 2], ":", color=line.get_color(),
                            label=f"{_agent_label(i)} vertical part")
        elif spec.kind == "team":
            x = traj[spec.signal]
            for j in range(3):
                line, = ax.plot(t, x[:, j], label=AXES[j])
                if spec.desired:
                    ax.plot(t, traj[spec.desired][:, 0, j], "--", color=line.get_color(),
                            label=f"{AXES[j]} desired")
        ax.set_xlabel("time (s)")
        ax.set_ylabel(spec.ylabel or f"{spec.signal} ({unit})")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8, ncol=2)
    fig.suptitle(f"Fig. {number}: {spec.caption}")
    fig.tight_layout()
    return fig


def save_figures(traj, numbers, out_dir: str | Path, formats=("png",)) -> list[Path]:
    """Save figures as ``fig-<number>.<fmt>``, each written under a temporary name first."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    written = []
    for number in numbers:
        fig = figure(traj, number)
        for fmt in formats:
            path = out_dir / f"fig-{number}.{fmt}"
            tmp = path.with_name(f".{path.name}.part")
            fig.savefig(tmp, format=fmt, dpi=110)
            os.replace(tmp, path)
            written.append(path)
        plt.close(fig)
    return written
