"""The interactive 3D viewer of a run: one self-contained HTML file (plotly, its JavaScript
embedded), which opens offline in any browser, with no server.

The scene: each quadcopter as its body frame with four rotor arms and its thrust vector, the
aerial manipulators' arms, the payload (a point, or a rigid body with its frame), the links
from the payload to each contact and the contact forces as arrows, the paths as trails; a
time slider, play (real time and faster) and pause, a camera that follows the payload or
stays fixed. Beside it, the payload's position, the contact forces and the thrusts (or the
mass estimates) against time, with a cursor that moves with the slider.

Why plotly: it draws 3D scenes and time plots in one page from Python, its animation
frames, slider and buttons need no code of ours in JavaScript, and ``include_plotlyjs=True``
puts its whole library in the file, so the page works offline and years later (docs/view.md).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .atomic import atomic_path

MAX_FRAMES = 150            # animation frames (the trajectory is sampled at their times)
AGENT_COLORS = ("#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b", "#e377c2",
                "#17becf")


def _segments(starts: np.ndarray, ends: np.ndarray):
    """x, y, z lists of line segments (M, 3) -> (M, 3), None between them (one trace)."""
    pts = np.full((len(starts) * 3, 3), np.nan)
    pts[0::3], pts[1::3] = starts, ends
    return [[None if np.isnan(v) else float(v) for v in pts[:, j]] for j in range(3)]


def _points(p: np.ndarray):
    return [[float(v) for v in p[:, j]] for j in range(3)]


class _Scene:
    """The geometry to draw at each output time, from a trajectory's signals."""

    def __init__(self, traj, arm: float | None = None):
        self.t, self.n = traj.t, traj.n_agents
        self.x_c, self.f, self.F, self.R = traj["x_c"], traj["f"], traj["F"], traj["R"]
        self.attach = traj["x"] - traj["z"]            # a_i = x_i - z_i (2.3)
        q = traj.signals.get("q")
        self.body = (q[:, :, :3] if q is not None and np.isfinite(q).all() else traj["x"])
        arm_points = traj.signals.get("arm_points")
        self.arm_points = (arm_points if arm_points is not None
                           and np.isfinite(arm_points).all() else None)
        q_c = traj.signals.get("q_c")
        self.R_c = (None if q_c is None or not np.isfinite(q_c).all() else _rotations(q_c))
        reach = np.nanmax(np.linalg.norm(self.body - self.x_c[:, None], axis=-1))
        self.span = max(0.6, 2.6 * float(reach))     # the followed view's edge, m
        self.arm = arm or 0.12 * self.span              # rotor arm drawn, m
        big = np.nanmax(np.linalg.norm(np.concatenate([self.f, self.F], axis=1), axis=-1))
        self.scale = 0.3 * self.span / big if big > 0 else 0.0   # m per N, arrows
        self.radius = 0.08 * self.span

    def traces(self, k: int, trail_k: np.ndarray):
        """The scene's traces at row ``k`` (dicts of plotly Scatter3d properties), the trails
        through rows ``trail_k``."""
        body, R = self.body[k], self.R[k]
        e1, e2 = R[:, :, 0], R[:, :, 1]
        arms_a = np.concatenate([body - self.arm * e1, body - self.arm * e2])
        arms_b = np.concatenate([body + self.arm * e1, body + self.arm * e2])
        rotors = np.concatenate([arms_a, arms_b])
        thrust_tip = body + self.scale * self.F[k]
        force_tip = self.attach[k] + self.scale * self.f[k]
        links_a = np.concatenate([np.repeat(self.x_c[k][None], self.n, 0), self.attach[k]])
        links_b = np.concatenate([self.attach[k], self.body[k]])
        if self.arm_points is not None:   # body -> joint 1 -> joint 2 -> end effector
            chain = np.concatenate([body[:, None], self.arm_points[k]], axis=1)
            links_a = np.concatenate([links_a, chain[:, :-1].reshape(-1, 3)])
            links_b = np.concatenate([links_b, chain[:, 1:].reshape(-1, 3)])
        out = [
            dict(name="rotor arms", mode="lines", line=dict(color="#333", width=6),
                 **dict(zip("xyz", _segments(arms_a, arms_b)))),
            dict(name="rotors", mode="markers", marker=dict(size=4, color="#555"),
                 **dict(zip("xyz", _points(rotors)))),
            dict(name="quadcopters", mode="markers+text", text=[str(i + 1) for i in range(self.n)],
                 marker=dict(size=5, color=[AGENT_COLORS[i % 8] for i in range(self.n)]),
                 **dict(zip("xyz", _points(body)))),
            dict(name=f"thrust T R e3 (1 m = {1 / self.scale:.0f} N)" if self.scale else "thrust",
                 mode="lines", line=dict(color="#ff7f0e", width=5),
                 **dict(zip("xyz", _segments(body, thrust_tip)))),
            dict(name="contact force f_i on the payload", mode="lines",
                 line=dict(color="#d62728", width=5),
                 **dict(zip("xyz", _segments(self.attach[k], force_tip)))),
            dict(name="arrow heads", mode="markers", showlegend=False,
                 marker=dict(size=3, symbol="diamond", color=["#ff7f0e"] * self.n
                             + ["#d62728"] * self.n),
                 **dict(zip("xyz", _points(np.concatenate([thrust_tip, force_tip]))))),
            dict(name="links, contacts, arms", mode="lines", line=dict(color="#7f7f7f", width=3),
                 **dict(zip("xyz", _segments(links_a, links_b)))),
            dict(name="payload", mode="markers", marker=dict(size=10, color="#111"),
                 **dict(zip("xyz", _points(self.x_c[k][None])))),
        ]
        for j, color in enumerate(("#e41a1c", "#4daf4a", "#377eb8")):   # payload frame
            tip = self.x_c[k] + (self.radius * 2 * self.R_c[k][:, j] if self.R_c is not None
                                 else np.nan)
            out.append(dict(name="payload frame" if j == 0 else f"payload frame {j}",
                            mode="lines", showlegend=j == 0 and self.R_c is not None,
                            line=dict(color=color, width=6),
                            **dict(zip("xyz", _segments(self.x_c[k][None], np.atleast_2d(tip))))))
        paths = np.concatenate([self.x_c[trail_k][:, None], self.body[trail_k]], axis=1)
        xs = [[], [], []]
        for who in range(paths.shape[1]):
            for j in range(3):
                xs[j] += [float(v) for v in paths[:, who, j]] + [None]
        out.append(dict(name="trails", mode="lines", line=dict(color="#9ecae1", width=2),
                        **dict(zip("xyz", xs))))
        return out

    def ranges(self, k: int | None):
        """Axis ranges: around the payload at row ``k``, or (None) around the whole run."""
        if k is not None:
            c, h = self.x_c[k], self.span / 2
            return [[float(c[j] - h), float(c[j] + h)] for j in range(3)]
        pts = np.concatenate([self.x_c, self.body.reshape(-1, 3)])
        lo, hi = np.nanmin(pts, 0), np.nanmax(pts, 0)
        c, h = (lo + hi) / 2, max(float(np.max(hi - lo)) / 2, self.span / 2) * 1.1
        return [[float(c[j] - h), float(c[j] + h)] for j in range(3)]


def _rotations(q: np.ndarray) -> np.ndarray:
    """Rotation matrices (K, 3, 3) of unit quaternions [q0, qv] (K, 4)."""
    w, x, y, z = (q[:, j] for j in range(4))
    return np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
        np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
        np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1),
    ], -2)


def _time_plots(traj):
    """(title, unit, [(label, values (K,))]) of the plots beside the scene."""
    n = traj.n_agents
    plots = [("payload position x_c", "m",
              [(f"x_c {a}", traj["x_c"][:, j]) for j, a in enumerate("xyz")]),
             ("contact force |f_i|", "N",
              [(f"|f_{i + 1}|", np.linalg.norm(traj["f"][:, i], axis=-1)) for i in range(n)])]
    for name, title, unit in (("thrust", "thrust T_i", "N"), ("M_hat", "mass estimate M_hat_i",
                                                                "kg")):
        if np.isfinite(traj[name]).all():
            plots.append((title, unit, [(f"{name} {i + 1}", traj[name][:, i]) for i in range(n)]))
            break
    return plots


def figure(traj, camera: str = "follow", max_frames: int = MAX_FRAMES) -> dict:
    """The viewer as a plotly figure dict (``camera``: "follow" the payload or "fixed").

    The layout and the first frame go through plotly's graph objects; the animation frames
    are plain dicts, since validating their 150 x 12 traces took 90 % of the time (4 s)."""
    import plotly.graph_objects as go  # noqa: PLC0415
    from plotly.subplots import make_subplots  # noqa: PLC0415

    if camera not in ("follow", "fixed"):
        raise ValueError(f"camera: 'follow' or 'fixed', got {camera!r}")
    scene = _Scene(traj)
    K = traj.t.size
    rows = np.unique(np.linspace(0, K - 1, min(max_frames, K)).round().astype(int))
    plots = _time_plots(traj)
    fig = make_subplots(
        rows=len(plots), cols=2, column_widths=[0.62, 0.38], horizontal_spacing=0.06,
        vertical_spacing=0.08,
        specs=[[{"type": "scene", "rowspan": len(plots)}, {"type": "xy"}]]
        + [[None, {"type": "xy"}] for _ in plots[1:]])
    start = scene.traces(rows[0], rows[:1])
    for tr in start:
        fig.add_trace(go.Scatter3d(**tr), row=1, col=1)
    n_scene = len(start)
    cursors = []
    for r, (title, unit, series) in enumerate(plots, start=1):
        for s, (label, values) in enumerate(series):
            fig.add_trace(go.Scatter(x=traj.t, y=values, name=label, mode="lines",
                                     line=dict(width=1.5, color=AGENT_COLORS[s % 8]),
                                     showlegend=False, hovertemplate=f"{label}: %{{y:.4g}} {unit}"
                                     "<br>t = %{x:.2f} s<extra></extra>"), row=r, col=2)
        lo = float(np.nanmin([np.nanmin(v) for _, v in series]))
        hi = float(np.nanmax([np.nanmax(v) for _, v in series]))
        pad = 0.05 * (hi - lo or 1.0)
        cursors.append((len(fig.data), [lo - pad, hi + pad]))
        fig.add_trace(go.Scatter(x=[traj.t[0]] * 2, y=[lo - pad, hi + pad], mode="lines",
                                 line=dict(color="black", width=1, dash="dot"),
                                 showlegend=False, hoverinfo="skip", name="cursor"), row=r, col=2)
        fig.update_yaxes(title_text=f"{title}, {unit}", row=r, col=2, range=[lo - pad, hi + pad])
    fig.update_xaxes(title_text="t, s", row=len(plots), col=2)
    changing = list(range(n_scene)) + [c for c, _ in cursors]
    frames = []
    for k in rows:
        data = [{"type": "scatter3d", **tr} for tr in scene.traces(k, rows[rows <= k])]
        data += [{"type": "scatter", "x": [float(traj.t[k])] * 2, "y": span}
                 for _, span in cursors]
        layout = {}
        if camera == "follow":
            xr, yr, zr = scene.ranges(k)
            layout = dict(scene=dict(xaxis=dict(range=xr), yaxis=dict(range=yr),
                                     zaxis=dict(range=zr)))
        frames.append(dict(name=f"{traj.t[k]:.2f}", data=data, traces=changing,
                           layout=layout))
    xr, yr, zr = scene.ranges(rows[0] if camera == "follow" else None)
    step_ms = 1000 * float(np.median(np.diff(traj.t[rows]))) if rows.size > 1 else 100.0

    def play(speed):
        return dict(label=f"\u25b6 {speed:g}x", method="animate",
                    args=[None, dict(frame=dict(duration=step_ms / speed, redraw=True),
                                     transition=dict(duration=0), fromcurrent=True,
                                     mode="immediate")])

    name = traj.meta.get("scenario", {}).get("name", "run")
    fig.update_layout(
        title=dict(text=f"{name}: {traj.meta.get('scenario', {}).get('title', '')}", x=0.01),
        height=600, margin=dict(l=10, r=10, t=50, b=10), legend=dict(x=0.0, y=0.95),
        scene=dict(xaxis=dict(range=xr, title="x, m"), yaxis=dict(range=yr, title="y, m"),
                   zaxis=dict(range=zr, title="z, m"), aspectmode="cube",
                   camera=dict(eye=dict(x=1.4, y=-1.4, z=0.9))),
        updatemenus=[dict(type="buttons", direction="left", x=0.0, y=0.0, xanchor="left",
                          yanchor="top", pad=dict(t=40, r=10), showactive=False,
                          buttons=[play(1), play(4), dict(
                              label="\u275a\u275a pause", method="animate",
                              args=[[None], dict(frame=dict(duration=0, redraw=False),
                                                 mode="immediate", transition=dict(duration=0))])])],
        sliders=[dict(active=0, x=0.22, y=0.0, len=0.4, xanchor="left", yanchor="top",
                      pad=dict(t=30), currentvalue=dict(prefix="t = ", suffix=" s"),
                      steps=[dict(label=f["name"], method="animate",
                                  args=[[f["name"]], dict(mode="immediate", frame=dict(
                                      duration=0, redraw=True), transition=dict(duration=0))])
                             for f in frames])])
    return {**fig.to_dict(), "frames": frames}


def write_view(traj, path, camera: str = "follow", max_frames: int = MAX_FRAMES,
               include_plotlyjs=True) -> Path:
    """Write the viewer to ``path`` (HTML; plotly's JavaScript inside unless
    ``include_plotlyjs`` names a script beside it, as the reproduction's pages share one)."""
    import plotly.io as pio  # noqa: PLC0415

    fig = figure(traj, camera, max_frames)
    path = Path(path)
    with atomic_path(path) as tmp:
        pio.write_html(fig, tmp, include_plotlyjs=include_plotlyjs, full_html=True,
                       auto_play=False, validate=False,
                       config={"responsive": True, "displaylogo": False})
    return path
