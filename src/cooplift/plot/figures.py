"""Thesis figures by number. Each is a small spec (which signal, which component, what to draw
beside it) interpreted by a few plot kinds, so adding a figure is one table row."""

from __future__ import annotations

from pathlib import Path
from typing import NamedTuple, Optional

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from ..atomic import atomic_path  # noqa: E402
from ..signals import AGENT_NAMES  # noqa: E402
from ..signals import info as signal_info  # noqa: E402

AXES = "xyz"
COMPONENT_NAMES = {"euler": ("roll", "pitch", "yaw")}


class Spec(NamedTuple):
    kind: str        # agents | components | team | norm | estimates | agent1 | graph | snapshots
                     # | xy | payload_error | team_norm | velocity_errors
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
    # geometric SE(3) control (3.2.3)
    "3.7": Spec("components", "v", "Linear velocities of the agents (geometric control)", None,
                "v_d", "velocity (m/s)"),
    "3.8": Spec("team", "v_c", "Linear velocity of the payload", None, "v_d", "velocity (m/s)"),
    "3.9": Spec("agents", "thrust", "Thrust of each quadrotor", None, None, "thrust T (N)"),
    "3.10": Spec("agents", "torque", "Control input M_1", 0, None, "M_1 (N m)"),
    "3.11": Spec("agents", "torque", "Control input M_2", 1, None, "M_2 (N m)"),
    "3.12": Spec("agents", "torque", "Control input M_3", 2, None, "M_3 (N m)"),
    "3.13": Spec("agents", "psi_att", "Attitude error Psi = 0.5 ||R - R_d||^2", None, None,
                 "Psi (1)"),
    "3.14": Spec("components", "euler", "Euler angles of each agent (roll, pitch, yaw)", None,
                 "euler_des", "angle (deg)", DEG),
    "3.15": Spec("components", "f", "Contact forces", None, "f_d", "contact force (N)"),
    # Chapter 4: unknown mass, adaptive law (4.1.3)
    "4.1": Spec("agents", "euler", "Desired and actual roll angles (unknown M_c)", 0,
                "euler_des", "roll phi (deg)", DEG),
    "4.2": Spec("agents", "euler", "Desired and actual pitch angles (unknown M_c)", 1,
                "euler_des", "pitch theta (deg)", DEG),
    "4.3": Spec("agents", "thrust", "Thrusts converge and stay bounded", None, None,
                "thrust T (N)"),
    "4.4": Spec("components", "v", "Linear velocities of the agents", None, "v_d",
                "velocity (m/s)"),
    "4.5": Spec("team", "v_c", "Linear velocity of the payload", None, "v_d", "velocity (m/s)"),
    "4.6": Spec("components", "f", "Contact forces", None, "f_d", "contact force (N)"),
    "4.7": Spec("estimates", "M_hat", "Mass estimates; their sum converges to the payload mass"),
    # lift consensus, constant v_d (4.2.5)
    "4.8": Spec("graph", "M_hat", "Communication topology"),
    "4.9": Spec("norm", "xi", "Velocity error |v_i - v_d| of the agents", ylabel="|v_i - v_d| (m/s)"),
    "4.10": Spec("team", "v_c", "Linear velocity of the payload", None, "v_d",
                 "velocity (m/s)"),
    "4.11": Spec("norm", "f_error", "Contact-force error |f_i - f_i^d|",
                 ylabel="|f_i - f_i^d| (N)"),
    "4.12": Spec("estimates", "M_hat", "Mass estimates converge to M_c / 3 = 0.5 kg"),
    "4.13": Spec("agent1", "f", "Contact force of agent 1 (z: 0.5 g = 4.905 N)", None, "f_d",
                 "contact force (N)"),
    "4.14": Spec("agents", "euler", "Desired and actual roll angles", 0, "euler_des",
                 "roll phi (deg)", DEG),
    "4.15": Spec("agents", "euler", "Desired and actual pitch angles", 1, "euler_des",
                 "pitch theta (deg)", DEG),
    # lift consensus, time-varying v_d (4.2.6)
    "4.16": Spec("snapshots", "x", "Snapshots of agents and payload"),
    "4.17": Spec("xy", "x", "Positions of the agents and the payload in x and y"),
    "4.18": Spec("norm", "xi", "Velocity error |v_i - v_d| of the agents",
                 ylabel="|v_i - v_d| (m/s)"),
    "4.19": Spec("payload_error", "v_c", "Velocity error |v_c - v_d| of the payload",
                 ylabel="|v_c - v_d| (m/s)"),
    "4.20": Spec("team", "v_c", "Linear velocity of the payload", None, "v_d",
                 "velocity (m/s)"),
    "4.21": Spec("norm", "f_error", "Contact-force error |f_i - f_i^d|",
                 ylabel="|f_i - f_i^d| (N)"),
    "4.22": Spec("agent1", "f", "Contact force of agent 1", None, "f_d", "contact force (N)"),
    "4.23": Spec("estimates", "M_hat", "Mass estimates converge to M_c / 3 = 0.5 kg"),
    "4.24": Spec("agents", "euler", "Desired and actual roll angles", 0, "euler_des",
                 "roll phi (deg)", DEG),
    "4.25": Spec("agents", "euler", "Desired and actual pitch angles", 1, "euler_des",
                 "pitch theta (deg)", DEG),
    # Chapter 5: rigid payload, attitude by force setpoints (5.5.3-a: 5.1-5.4; -b-stable: 5.5-)
    "5.1": Spec("norm", "z_tilde", "Magnitude of z_tilde_i = z_i^d - z_i",
                ylabel="|z_tilde_i| (m)"),
    "5.2": Spec("velocity_errors", "xi", "Velocity errors of the agents and the payload",
                ylabel="|x' - v_d| (m/s)"),
    "5.3": Spec("team", "Omega_c", "Angular velocity of the payload Omega_c goes to zero",
                ylabel="Omega_c (rad/s)"),
    "5.4": Spec("team_norm", "q_v_e", "Orientation error |q_v^e| of the payload",
                ylabel="|q_v^e| (1)"),
    "5.5": Spec("snapshots", "x", "Agents and payload (disc, body x axis red, contact points)"),
    "5.6": Spec("norm", "z_tilde", "Magnitude of z_tilde_i goes to zero",
                ylabel="|z_tilde_i| (m)"),
    "5.7": Spec("velocity_errors", "xi", "Velocity errors of the agents and the payload",
                ylabel="|x' - v_d| (m/s)"),
    "5.8": Spec("team", "Omega_c", "Angular velocity of the payload Omega_c goes to zero",
                ylabel="Omega_c (rad/s)"),
    "5.9": Spec("team_norm", "q_v_e", "Orientation error |q_v^e| of the payload",
                ylabel="|q_v^e| (1)"),
    "5.10": Spec("agents", "euler", "Desired and actual roll angles", 0, "euler_des",
                 "roll phi (deg)", DEG),
    "5.11": Spec("agents", "euler", "Desired and actual pitch angles", 1, "euler_des",
                 "pitch theta (deg)", DEG),
    # Chapter 6: aerial manipulators, constant v_d (6.4.2) and quarter turn (6.4.3)
    "6.2": Spec("components", "v", "End-effector velocities of both agents", None, "v_d",
                "velocity (m/s)"),
    "6.3": Spec("team", "v_c", "Linear velocity of the payload", None, "v_d", "velocity (m/s)"),
    "6.4": Spec("estimates", "M_hat", "Mass estimates; their sum converges to 0.5 kg"),
    "6.5": Spec("components", "f", "Contact forces of both agents", None, "f_d",
                "contact force (N)"),
    "6.6": Spec("xy", "x", "End effectors and payload in x and y (time-varying v_d)"),
    "6.7": Spec("arm_snapshots", "arm_points", "Aerial manipulators and payload at several "
                "instants"),
    "6.8": Spec("components", "v", "End-effector velocities of both agents", None, "v_d",
                "velocity (m/s)"),
    "6.9": Spec("team", "v_c", "Desired and actual velocity of the payload", None, "v_d",
                "velocity (m/s)"),
    "6.10": Spec("estimates", "M_hat", "Mass estimates; their sum converges to 0.5 kg"),
    "6.11": Spec("components", "f", "Contact forces of both agents", None, "f_d",
                 "contact force (N)"),
    # cables (docs/cables.md): beyond the thesis
    "cables": Spec("agents", "tension", "Cable tensions (zero while slack)", None, None,
                   "tension T_i (N)"),
    "taut": Spec("agents", "taut", "Taut flags (1 taut, 0 slack)", None, None, "taut (1)"),
    "cable-path": Spec("team", "x_c", "Payload position and its waypoint path (dashed)", None,
                       "x_d", "position (m)"),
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
    special = {"graph": _graph, "snapshots": _snapshots, "agent1": _agent1,
               "arm_snapshots": _arm_snapshots}
    if spec.kind in special:
        fig = special[spec.kind](traj, spec)
    elif spec.kind == "components":
        fig, axs = plt.subplots(3, 1, figsize=(7, 7), sharex=True)
        x = traj[spec.signal] * spec.scale
        des = traj[spec.desired] if spec.desired else None
        for j, ax in enumerate(axs):
            for i in range(traj.n_agents):
                line, = ax.plot(t, x[:, i, j], label=_agent_label(i))
                if des is not None and spec.desired in AGENT_NAMES:
                    ax.plot(t, des[:, i, j] * spec.scale, "--", color=line.get_color(),
                            label=f"{_agent_label(i)} desired")
            if des is not None and spec.desired not in AGENT_NAMES:  # team reference, value row
                ax.plot(t, des[:, 0, j], "k--", label="desired")
            name = COMPONENT_NAMES.get(spec.signal, AXES)[j]
            ax.set_ylabel(f"{name} ({'deg' if spec.scale == DEG else unit})")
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
        elif spec.kind == "norm":
            x = np.linalg.norm(traj[spec.signal], axis=-1)
            for i in range(traj.n_agents):
                ax.plot(t, x[:, i], label=_agent_label(i))
        elif spec.kind == "payload_error":
            ax.plot(t, np.linalg.norm(traj["v_c"] - traj["v_d"][:, 0], axis=-1), label="payload")
        elif spec.kind == "team_norm":
            ax.semilogy(t, np.linalg.norm(traj[spec.signal], axis=-1), label="payload")
        elif spec.kind == "velocity_errors":
            x = np.linalg.norm(traj[spec.signal], axis=-1)
            for i in range(traj.n_agents):
                ax.plot(t, x[:, i], label=_agent_label(i))
            ax.plot(t, np.linalg.norm(traj["v_c"] - traj["v_d"][:, 0], axis=-1), "k--",
                    label="payload")
        elif spec.kind == "estimates":
            M = traj["M_hat"]
            for i in range(traj.n_agents):
                ax.plot(t, M[:, i], label=_agent_label(i))
            ax.plot(t, M.sum(axis=1), "k", label="sum")
            M_c = traj.meta["scenario"]["payload"]["mass"]
            ax.axhline(M_c, color="k", ls="--", lw=0.8, label=f"M_c = {M_c:g} kg")
            ax.axhline(M_c / traj.n_agents, color="gray", ls=":", lw=0.8,
                       label=f"M_c / N = {M_c / traj.n_agents:.3g} kg")
        elif spec.kind == "xy":
            x = traj["x"]
            for i in range(traj.n_agents):
                ax.plot(x[:, i, 0], x[:, i, 1], label=_agent_label(i))
            ax.plot(traj["x_c"][:, 0], traj["x_c"][:, 1], "k--", label="payload")
            ax.set_aspect("equal", adjustable="datalim")
        elif spec.kind == "team":
            x = traj[spec.signal]
            for j in range(3):
                line, = ax.plot(t, x[:, j], label=AXES[j])
                if spec.desired:
                    ax.plot(t, traj[spec.desired][:, 0, j], "--", color=line.get_color(),
                            label=f"{AXES[j]} desired")
        ax.set_xlabel("x (m)" if spec.kind == "xy" else "time (s)")
        ax.set_ylabel("y (m)" if spec.kind == "xy" else (spec.ylabel or f"{spec.signal} ({unit})"))
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8, ncol=2)
    fig.suptitle(f"Fig. {number}: {spec.caption}")
    fig.tight_layout()
    return fig


def _agent1(traj, spec):
    fig, axs = plt.subplots(3, 1, figsize=(7, 6), sharex=True)
    for j, ax in enumerate(axs):
        ax.plot(traj.t, traj[spec.signal][:, 0, j], label="agent 1")
        ax.plot(traj.t, traj[spec.desired][:, 0, j], "--", label="agent 1 desired")
        ax.set_ylabel(f"{AXES[j]} (N)")
        ax.grid(alpha=0.3)
    axs[0].legend(fontsize=8)
    axs[-1].set_xlabel("time (s)")
    return fig


def _graph(traj, spec):
    """The communication graph of the consensus law, agents on a circle."""
    from ..graph import laplacian  # noqa: PLC0415
    from ..schema import Scenario  # noqa: PLC0415

    sc = Scenario.model_validate(traj.meta["scenario"])
    n = sc.n
    L = laplacian(sc.control.estimation.graph, n) if sc.control.estimation.graph else np.zeros((n, n))
    ang = np.pi / 2 - 2 * np.pi * np.arange(n) / n
    xy = np.column_stack([np.cos(ang), np.sin(ang)])
    fig, ax = plt.subplots(figsize=(4.5, 4.5))
    for i in range(n):
        for j in range(i + 1, n):
            if L[i, j] != 0:
                ax.plot(*xy[[i, j]].T, "k-", lw=1.5, zorder=1)
    ax.scatter(*xy.T, s=900, c="#cfe3ff", edgecolors="k", zorder=2)
    for i in range(n):
        ax.annotate(str(i + 1), xy[i], ha="center", va="center", fontsize=14, zorder=3)
    ax.set_aspect("equal")
    ax.axis("off")
    ax.margins(0.25)
    return fig


def _snapshots(traj, spec, times=None):
    """3D snapshots: payload (disc of its radius), agents, links, at several instants."""
    if traj.meta["scenario"]["payload"].get("kind") == "rigid":
        return _rigid_snapshots(traj, times)
    x, xc = traj["x"], traj["x_c"]
    radius = traj.meta["scenario"]["payload"]["radius"]
    times = times or np.linspace(traj.t[0], traj.t[-1], 6)
    fig = plt.figure(figsize=(8, 6))
    ax = fig.add_subplot(projection="3d")
    ax.plot(*xc.T, "k:", lw=0.8)
    th = np.linspace(0, 2 * np.pi, 40)
    for k, tk in enumerate(times):
        j = int(np.argmin(np.abs(traj.t - tk)))
        c = xc[j]
        ax.plot(c[0] + radius * np.cos(th), c[1] + radius * np.sin(th), np.full_like(th, c[2]),
                color="0.3")
        for i in range(traj.n_agents):
            ax.plot(*np.column_stack([c, x[j, i]]), color=f"C{i}", lw=1.5)
            ax.scatter(*x[j, i], color=f"C{i}", s=25, label=_agent_label(i) if k == 0 else None)
        ax.text(*(c + [0, 0, 0.3]), f"{traj.t[j]:.1f} s", fontsize=7)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_zlabel("z (m)")
    ax.legend(fontsize=8)
    return fig


def _draw_manipulators(ax, traj, j, radius, rotor_arm):
    """Row j: each agent's quadrotor (rotor arms along body x and y), link 1, link 2, end
    effector, and the payload as a wireframe sphere."""
    pts, R, q = traj["arm_points"][j], traj["R"][j], traj["q"][j]
    for i in range(traj.n_agents):
        body = q[i, :3]
        for axis in (0, 1):
            ends = body + np.outer([-rotor_arm, rotor_arm], R[i][:, axis])
            ax.plot(*ends.T, color="0.2", lw=2)
        chain = np.vstack([body, pts[i]])   # CoM, joint 1, joint 2, end effector
        ax.plot(*chain[1:3].T, color=f"C{i}", lw=2.5)
        ax.plot(*chain[2:4].T, color=f"C{i}", lw=2.5, alpha=0.7)
        ax.plot(*chain[:2].T, color="0.2", lw=1)
        ax.scatter(*pts[i, 2], color=f"C{i}", s=18)
    u, v = np.meshgrid(np.linspace(0, 2 * np.pi, 16), np.linspace(0, np.pi, 9))
    c = traj["x_c"][j]
    ax.plot_wireframe(c[0] + radius * np.cos(u) * np.sin(v), c[1] + radius * np.sin(u) * np.sin(v),
                      c[2] + radius * np.cos(v), color="0.5", lw=0.4)


def _arm_snapshots(traj, spec, panels=5):
    """Paths of the quadrotors, end effectors and payload (first panel), then the aerial
    manipulators drawn as links around the payload at evenly spaced instants."""
    from ..models.manipulator import ManipulatorParams  # noqa: PLC0415

    radius = traj.meta["scenario"]["payload"]["radius"]
    rotor_arm = ManipulatorParams().d   # the model's rotor distance, for the drawing only
    fig = plt.figure(figsize=(12, 7.5))
    ax = fig.add_subplot(2, 3, 1, projection="3d")
    for i in range(traj.n_agents):
        ax.plot(*traj["q"][:, i, :3].T, color=f"C{i}", lw=0.8, ls=":", label=f"quadrotor {i + 1}")
        ax.plot(*traj["x"][:, i].T, color=f"C{i}", lw=1.2, label=f"end effector {i + 1}")
    ax.plot(*traj["x_c"].T, "k--", lw=1, label="payload")
    ax.set_title("paths", fontsize=9)
    ax.legend(fontsize=6)
    for k, tk in enumerate(np.linspace(traj.t[0], traj.t[-1], panels)):
        j = int(np.argmin(np.abs(traj.t - tk)))
        ax = fig.add_subplot(2, 3, k + 2, projection="3d")
        _draw_manipulators(ax, traj, j, radius, rotor_arm)
        c = traj["x_c"][j]
        for setlim, cj in zip((ax.set_xlim, ax.set_ylim, ax.set_zlim), c + [0, 0, 0.2]):
            setlim(cj - 0.5, cj + 0.5)
        ax.set_box_aspect((1, 1, 1))
        ax.set_title(f"t = {traj.t[j]:.1f} s", fontsize=9)
    for ax in fig.axes:
        ax.set_xlabel("x (m)", fontsize=7)
        ax.set_ylabel("y (m)", fontsize=7)
        ax.set_zlabel("z (m)", fontsize=7)
        ax.tick_params(labelsize=6)
    return fig


def save_figure(fig, out_dir: Path, number: str, formats=("png",)) -> list[Path]:
    """Save one figure as ``fig-<number>.<fmt>``, each under a temporary name first, and close
    it."""
    written = []
    for fmt in formats:
        path = Path(out_dir) / f"fig-{number}.{fmt}"
        with atomic_path(path) as tmp:
            fig.savefig(tmp, format=fmt, dpi=110)
        written.append(path)
    plt.close(fig)
    return written


def _rigid_snapshots(traj, times=None):
    """Fig. 5.5: one 3D panel per instant of the first 20 s, centred on the payload and to
    scale, so its rotation is visible: the disc in its body x-y plane, its body x axis (red),
    the contact points a_i = x_c + R_c r_i (5.5, light blue) and the agents."""
    # scipy's rotation, not geometry.quat_to_R: a compiled function would load numba into the
    # drawing process (1 s of the figures of a run)
    from scipy.spatial.transform import Rotation  # noqa: PLC0415

    sc = traj.meta["scenario"]
    radius = sc["payload"]["radius"]
    r_body = np.array([a["attachment"] for a in sc["agents"]])
    times = times or np.linspace(traj.t[0], min(traj.t[-1], 20.0), 6)
    th = np.linspace(0, 2 * np.pi, 60)
    disc = radius * np.column_stack([np.cos(th), np.sin(th), np.zeros_like(th)])
    fig = plt.figure(figsize=(11, 7))
    half = 1.6 * radius
    for k, tk in enumerate(times):
        j = int(np.argmin(np.abs(traj.t - tk)))
        ax = fig.add_subplot(2, (len(times) + 1) // 2, k + 1, projection="3d")
        c, R = traj["x_c"][j], Rotation.from_quat(np.roll(traj["q_c"][j], -1)).as_matrix()
        ax.plot(*(c + disc @ R.T).T, color="0.3")
        ax.plot(*np.column_stack([c, c + 1.3 * radius * R[:, 0]]), color="red", lw=2.5,
                label="payload x axis")
        anchors = c + r_body @ R.T
        ax.scatter(*anchors.T, color="deepskyblue", s=18, label="contact points a_i")
        for i in range(traj.n_agents):
            xi = traj["x"][j, i]
            ax.plot(*np.column_stack([anchors[i], xi]), color=f"C{i}", lw=1.5)
            ax.scatter(*xi, color=f"C{i}", s=30, label=_agent_label(i))
        for set_lim, v in zip((ax.set_xlim, ax.set_ylim, ax.set_zlim), c):
            set_lim(v - half, v + half)
        ax.set_box_aspect((1, 1, 1))
        ax.set_title(f"t = {traj.t[j]:.1f} s, x_c = {c[0]:.1f} m", fontsize=9)
        ax.tick_params(labelsize=6)
        if k == 0:
            ax.legend(fontsize=7, loc="upper left")
    return fig


def save_figures(traj, numbers, out_dir: str | Path, formats=("png",)) -> list[Path]:
    """Save the thesis figures ``numbers`` of ``traj`` (see :func:`save_figure`)."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    return [path for number in numbers
            for path in save_figure(figure(traj, number), out_dir, number, formats)]
