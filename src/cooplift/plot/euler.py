"""Figures 2.2 and 2.3: ZYX Euler angles (2.11) and gimbal lock (section 2.3.1), drawn from
:mod:`cooplift.geometry` rather than from a simulation."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from ..geometry import euler_to_R, gimbal_margin  # noqa: E402
from ..models.manipulator import euler_rate_matrix  # noqa: E402
from .figures import save_figure  # noqa: E402

DEG = np.pi / 180.0
AXIS_COLORS = ("tab:red", "tab:green", "tab:blue")


def _frame(ax, R, origin, label, style="-", scale=1.0):
    """Draw the columns of R (the body axes in the inertial frame) from ``origin``."""
    for j, name in enumerate("xyz"):
        tip = origin + scale * R[:, j]
        ax.plot(*np.column_stack([origin, tip]), style, color=AXIS_COLORS[j], lw=2)
        ax.text(*tip, f"{name}{label}", color=AXIS_COLORS[j], fontsize=8)


def _setup(ax, title):
    ax.set_title(title, fontsize=9)
    ax.set_xlim(-1, 1)
    ax.set_ylim(-1, 1)
    ax.set_zlim(-1, 1)
    ax.set_xlabel("x (inertial)")
    ax.set_ylabel("y")
    ax.set_zlabel("z")
    ax.set_box_aspect((1, 1, 1))


def figure_2_2(phi=30.0, theta=25.0, psi=40.0):
    """Fig. 2.2: R = Rz(psi) Ry(theta) Rx(phi) built by three successive rotations, each
    about an axis of the frame before it (yaw about z, pitch about y', roll about x'')."""
    steps = [(0.0, 0.0, 0.0, "inertial frame", ""),
             (0.0, 0.0, psi, f"yaw psi = {psi:g} deg about z", "'"),
             (0.0, theta, psi, f"pitch theta = {theta:g} deg about y'", "''"),
             (phi, theta, psi, f"roll phi = {phi:g} deg about x'' (body frame)", "_b")]
    fig = plt.figure(figsize=(11, 3.4))
    previous = np.eye(3)
    for k, (f, t, p, title, label) in enumerate(steps):
        ax = fig.add_subplot(1, 4, k + 1, projection="3d")
        R = euler_to_R(np.array([f, t, p]) * DEG)
        if k:
            _frame(ax, previous, np.zeros(3), "", style=":", scale=0.8)
        _frame(ax, R, np.zeros(3), label)
        _setup(ax, title)
        previous = R
    fig.suptitle("Fig. 2.2: ZYX Euler angles, R = Rz(psi) Ry(theta) Rx(phi) (2.11)")
    fig.tight_layout()
    return fig


def figure_2_3():
    """Fig. 2.3: gimbal lock. At theta = 90 deg roll and yaw turn the body about the same axis:
    (phi, psi) = (30, 0) and (0, -30) deg give the same R, and the Euler-rate map loses rank
    (its smallest singular value and |cos theta| go to zero)."""
    fig = plt.figure(figsize=(11, 3.8))
    ax = fig.add_subplot(1, 3, 1, projection="3d")
    R_a = euler_to_R(np.array([30.0, 90.0, 0.0]) * DEG)
    R_b = euler_to_R(np.array([0.0, 90.0, -30.0]) * DEG)
    _frame(ax, R_a, np.zeros(3), "_b")
    _frame(ax, R_b, np.zeros(3), "", style="--", scale=0.8)
    _setup(ax, "theta = 90 deg: (phi, psi) = (30, 0) deg solid,\n(0, -30) deg dashed: same R "
           f"(|dR| = {np.abs(R_a - R_b).max():.0e})")
    ax2 = fig.add_subplot(1, 3, 2, projection="3d")
    for psi, style in ((0.0, "-"), (30.0, "--"), (60.0, ":")):
        _frame(ax2, euler_to_R(np.array([psi, 90.0, psi]) * DEG), np.zeros(3), "",
               style=style, scale=1.0 - psi / 200)
    _setup(ax2, "theta = 90 deg, phi = psi = 0, 30, 60 deg:\nequal roll and yaw cancel")
    ax3 = fig.add_subplot(1, 3, 3)
    theta = np.linspace(-89.99, 89.99, 721) * DEG
    sv = [np.linalg.svd(euler_rate_matrix(np.array([0.3, t, 0.2])), compute_uv=False)[-1]
          for t in theta]
    ax3.plot(theta / DEG, sv, label="smallest singular value of the\nEuler-rate map T(Phi)")
    ax3.plot(theta / DEG, [gimbal_margin(t) for t in theta], "--", label="|cos theta|")
    ax3.axvline(90, color="k", lw=0.8)
    ax3.axvline(-90, color="k", lw=0.8)
    ax3.set_xlabel("pitch theta (deg)")
    ax3.set_ylabel("(1)")
    ax3.grid(alpha=0.3)
    ax3.legend(fontsize=8)
    ax3.set_title("rank loss at theta = +/-90 deg", fontsize=9)
    fig.suptitle("Fig. 2.3: ZYX Euler angles and gimbal lock (theta = 90 deg)")
    fig.tight_layout()
    return fig


ROTATION_FIGURES = {"2.2": figure_2_2, "2.3": figure_2_3}


def save_rotation_figures(out_dir: Path, formats=("png",)) -> list[Path]:
    """Write fig-2.2 and fig-2.3 to ``out_dir``; return the PNG paths."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    return [path for number, make in ROTATION_FIGURES.items()
            for path in save_figure(make(), out_dir, number, formats) if path.suffix == ".png"]
