"""The numbers every environment shares, for K copies at once: the action's meaning, the
observations and their names, the reward terms and the reasons an episode ends.

:class:`Team` holds the compiled copies (copies.py), turns normalized actions (K, N, 3) into
each agent's force command, steps, and reads the new states and signal rows, all with numpy
over the copies (no Python loop per copy in a step).
"""

from __future__ import annotations

from typing import Optional

import numpy as np

from .. import signals
from ..control.external import EXT_ADD, EXT_REPLACE
from ..loading import apply_overrides, from_dict, read_document
from ..params import P_M, P_PSI
from ..schema import Scenario
from ..status import report
from . import compiled
from .copies import Copies, check_structure
from .randomize import randomizer

#: Action spaces: what the normalized action a_i in [-1, 1]^3 of agent i means.
#:   force            F_i = F_h,i (e3 + a_i), F_h,i = (m_i + M_c / N) g: the desired force, the
#:                    input of the force-to-attitude map (3.4)-(3.8); the attitude loop runs
#:   thrust_attitude  T_i = F_h,i (1 + a_i0), roll a_i1 and pitch a_i2 times ``max_angle``, yaw
#:                    the scenario's: the desired force T_i R(Phi_i^d) e3 (2.9)
#:   residual         F_i = (the scenario's law, (3.1)/(4.2)/(5.19)) + residual_scale F_h,i a_i
ACTIONS = ("force", "thrust_attitude", "residual")
#: Reward terms, each <= 0, and their default weights.
REWARD_WEIGHTS = {"velocity": 1.0, "position": 0.0, "attitude": 1.0, "squeeze": 0.1,
                  "effort": 0.01}
REWARD_TERMS = {
    "velocity": "-|x_c' - v^d|^2 (m^2/s^2): payload velocity tracking",
    "position": "-|x_c - x_c(0) - int v^d dt|^2 (m^2): payload position tracking",
    "attitude": "-|q_v^e|^2, the vector part of (q^d)^* q_c (5.16) (rigid payload; q^d the "
                "law's target, else level): payload attitude",
    "squeeze": "-mean_i |f_i - f_i^d|^2 / F_share^2, f_i^d = squeeze_i + s(t) M_c g / N e3 "
               "the true setpoint, F_share = M_c g / N: squeeze-force tracking",
    "effort": "-mean_i ((T_i - F_h,i) / F_h,i)^2: thrust effort about hover",
}
E3 = np.array([0.0, 0.0, 1.0])
_FLOAT32_MAX = float(np.finfo(np.float32).max)


def float32(a) -> np.ndarray:
    """``a`` as float32, observations beyond float32's range clipped to it: a step that
    diverges (the one that ends its episode) gives a finite observation, without numpy's
    overflow warning; NaN stays NaN."""
    return np.clip(a, -_FLOAT32_MAX, _FLOAT32_MAX).astype(np.float32)


def _agent_cols(n, name, j=None):
    off, size = signals.AGENT_OFFSET[name], signals.info(name).size
    cols = np.array([[i * signals.NS_AGENT + off + c for c in range(size)] for i in range(n)])
    return cols if j is None else cols[:, j]


def _team_cols(n, name, size=None):
    off = n * signals.NS_AGENT + signals.TEAM_OFFSET[name]
    return np.arange(off, off + (size or signals.info(name).size))


def scenario(source, overrides: Optional[dict]) -> tuple[Scenario, dict]:
    """A scenario and its document from a built-in name, a TOML path or a Scenario."""
    if isinstance(source, Scenario):
        doc = source.model_dump(exclude_unset=True)
        name = source.name
    else:
        doc, name = read_document(source)
    doc = apply_overrides(doc, overrides or {})
    return from_dict(doc, name), doc


class Team:
    """K copies of a scenario under normalized actions; see the module and envs/transport.py
    for the arguments."""

    def __init__(self, source, K: int = 1, rate: float = 100.0, action: str = "force",
                 law: Optional[str] = None, reward: Optional[dict] = None, randomize=None,
                 overrides: Optional[dict] = None, max_thrust: Optional[float] = None,
                 max_tilt: float = 1.0, max_deviation: float = 2.0, residual_scale: float = 0.2,
                 max_angle: float = 0.5, threads: Optional[int] = None):
        if action not in ACTIONS:
            raise ValueError(f"action: must be one of {', '.join(ACTIONS)}, got {action!r}")
        if not (np.isfinite(rate) and rate > 0):
            raise ValueError(f"rate: must be a positive control rate (Hz), got {rate}")
        weights = dict(REWARD_WEIGHTS)
        for k, w in (reward or {}).items():
            if k not in REWARD_WEIGHTS:
                raise ValueError(f"reward: unknown term {k!r} (terms: {', '.join(REWARD_TERMS)})")
            if not np.isfinite(w):
                raise ValueError(f"reward.{k}: the weight must be finite, got {w}")
            weights[k] = float(w)
        for name, v in (("max_tilt", max_tilt), ("max_deviation", max_deviation),
                        ("residual_scale", residual_scale), ("max_angle", max_angle),
                        ("max_thrust", 1.0 if max_thrust is None else max_thrust)):
            if not v > 0:
                raise ValueError(f"{name}: must be positive, got {v}")
        overrides = dict(overrides or {})
        if law is not None:
            overrides["control.law"] = law
        sc, doc = scenario(source, overrides)
        check_structure(sc)
        self.scenario, self.weights, self.action = sc, weights, action
        self.rate, self.period = float(rate), 1.0 / rate
        # the scenario's step, shortened to divide the control period
        self.n_steps = max(1, int(np.ceil(self.period / sc.simulation.dt - 1e-9)))
        self.t_final = float(sc.simulation.t_final)
        self.randomizer = randomizer(randomize, doc, sc.name)
        self.copies = Copies(sc, K, self.n_steps, self.period / self.n_steps,
                             EXT_ADD if action == "residual" else EXT_REPLACE, threads)
        c = self.copies
        self.K, self.n = K, c.p.n
        self.max_thrust, self.max_tilt = max_thrust, float(max_tilt)
        self.max_deviation, self.residual_scale = float(max_deviation), float(residual_scale)
        self.max_angle = float(max_angle)
        self.values: list[dict] = [{} for _ in range(K)]
        self._index(c)

    # ------------------------------------------------------------------ layout
    def _index(self, c: Copies) -> None:
        n, lay = self.n, c.layout
        sl = lay.slices()
        self.col_f = _agent_cols(n, "f")
        self.col_Fcmd = _agent_cols(n, "F_cmd")
        self.col_fm = col_fm = _agent_cols(n, "f_meas")
        self.col_sq = _agent_cols(n, "squeeze")[:, :3]
        self.col_shape = int(_team_cols(n, "shape", 1)[0])
        self.col_T = _agent_cols(n, "thrust", 0)
        self.col_vd = _team_cols(n, "v_d", 3)
        self.i_xc, self.i_vc = lay.index("x_c"), lay.index("v_c")
        self.i_qc = lay.index("q_c") if "q_c" in sl else np.zeros(0, dtype=np.int64)
        i_x = [lay.index("x", i) for i in range(n)]
        law = c.p.law
        q_d = np.array(law.q_d) if law is not None else np.array([1.0, 0.0, 0.0, 0.0])
        # observation: (kind, columns, sub, scale, name); kinds as compiled.readings
        share = self.scenario.payload.mass * self.scenario.simulation.gravity / n
        parts = [(1, self.col_vd, None, 1.0, "v_d"),
                 (3, self.i_xc, np.arange(3), 1.0, "x_c - x_ref"),
                 (0, self.i_vc, None, 1.0, "v_c")]
        if "q_c" in sl:
            parts += [(0, lay.index("q_c"), None, 1.0, "q_c"),
                      (0, lay.index("Omega_c"), None, 1.0, "Omega_c")]
        self.agent_obs = []   # per agent: its columns of the observation
        for i in range(n):
            who, start = f"agent {i + 1} ", sum(np.size(p[1]) for p in parts)
            parts += [(2, i_x[i], self.i_xc, 1.0, who + "x - x_c"),
                      (0, lay.index("v", i), None, 1.0, who + "v")]
            if "Phi" in sl:
                parts += [(0, lay.index("Phi", i), None, 1.0, who + "Phi"),
                          (0, lay.index("Phi_rate", i), None, 10.0, who + "Phi_rate")]
            parts += [(1, col_fm[i], None, share, who + "f_meas")]
            if "M_hat" in sl:
                parts += [(0, lay.index("M_hat", i), None, self.scenario.payload.mass / n,
                           who + "M_hat")]
            self.agent_obs.append(np.arange(start, sum(np.size(p[1]) for p in parts)))
        kind, col, sub, scale, self.obs_names = [], [], [], [], []
        for k, cols, subs, sc, name in parts:
            cols = np.atleast_1d(cols)
            kind += [k] * cols.size
            col += cols.tolist()
            sub += (subs.tolist() if subs is not None else [-1] * cols.size)
            scale += [sc] * cols.size
            unit = "" if sc == 1.0 else f" / {sc:.4g}"
            self.obs_names += ([f"{name}{unit}"] if cols.size == 1 else
                               [f"{name}[{j}]{unit}" for j in range(cols.size)])
        self.obs_size = len(self.obs_names)
        K = self.K
        self.A = np.zeros((K, n, 3))                 # the normalized actions
        self.Fh = np.zeros((K, n))                   # hover force F_h,i per copy
        self.OBS = np.zeros((K, self.obs_size))
        self.TERMS = np.zeros((K, len(REWARD_TERMS)))
        self.FLAGS = np.zeros((K, 4))
        self.D, self.VD = np.zeros((K, 3)), np.zeros((K, 3))   # int v^d dt; last v^d
        self.F_prev = np.full((K, n, 3), np.nan)
        self.w = np.array([self.weights[k] for k in REWARD_TERMS])
        self.psi = c.agent[:, :, P_PSI]
        self._hover()
        self._cmd_args = (ACTIONS.index(self.action), self.A, self.Fh, self.psi, self.rate,
                          self.max_angle, self.residual_scale, c.F, c.F1, self.F_prev)
        self._read_args = (
            c.Y, c.Y0, c.S, c.T, self.D, self.VD, self.period, c.status,
            np.array(kind, np.int64), np.array(col, np.int64), np.array(sub, np.int64),
            1.0 / np.array(scale), self.OBS, self.i_xc, self.i_vc, self.i_qc, q_d,
            self.col_vd, self.col_f, self.col_sq, self.col_shape, self.col_T,
            _agent_cols(n, "b3", 2), c.M_c, float(c.p.core.g), self.Fh,
            float(self.max_thrust or 0.0), self.max_tilt, self.max_deviation, self.t_final,
            self.TERMS, self.FLAGS)
        cmd = compiled.entry(compiled.command, (0, 0) + self._cmd_args)
        read = compiled.entry(compiled.readings, (0, 0) + self._read_args)
        kernel = c._call
        cmd_args, read_args, kernel_args = self._cmd_args, self._read_args, c._args

        def run(lo, hi):   # one range of copies: command, plant, readings
            cmd(lo, hi, *cmd_args)
            kernel(lo, hi, *kernel_args)
            read(lo, hi, *read_args)

        def look(lo, hi):   # the readings alone, at the copies' states
            read(lo, hi, *read_args)

        self._run, self._look = run, look

    def _hover(self) -> None:
        c = self.copies   # F_h,i = (m_i + M_c / N) g
        self.Fh[:] = (c.agent[:, :, P_M] + c.M_c[:, None] / self.n) * c.p.core.g

    # ------------------------------------------------------------------ episodes
    def reset(self, k: int, rng: np.random.Generator) -> dict:
        """Copy k to a new episode: drawn parameters (with a randomization spec), t = 0."""
        c = self.copies
        if self.randomizer is not None:
            sc, values = self.randomizer.draw(rng)
            c.set(k, sc)
            self.values[k] = values
            self._hover()
        else:
            c.restart(k)
        self.D[k] = 0.0
        self.F_prev[k] = np.nan
        # a neutral command for the signal rows at the start
        c.F[k] = 0.0 if self.action == "residual" else self.Fh[k][:, None] * E3
        c.F1[k] = 0.0
        c.evaluate(k)
        self.VD[k] = c.S[k, self.col_vd]
        self._look(k, k + 1)
        return self.values[k]

    # ------------------------------------------------------------------ step
    def step(self) -> None:
        """Every copy one control period on under the actions in ``A``; then the readings
        ``OBS``, ``TERMS``, ``FLAGS``."""
        self.copies.run(self._run)

    def observe(self) -> np.ndarray:
        """Normalized observations (K, obs_size), float32 (:func:`float32`)."""
        return float32(self.OBS)

    def terms(self, k: int) -> dict:
        return dict(zip(REWARD_TERMS, self.TERMS[k].tolist()))

    def reward(self) -> np.ndarray:
        return self.TERMS @ self.w

    def reason(self, k: int) -> str:
        """Why copy k's episode ended ('' if it goes on or was truncated)."""
        c = self.copies
        why, i, value, limit = self.FLAGS[k]
        t = f"at t = {c.T[k]:.4f} s"
        if why == compiled.FAILED:
            return "diverged: " + report(c.status[k, :4])["message"]
        if why == compiled.THRUST:
            return (f"thrust limit: agent {int(i) + 1}'s thrust {value:.4g} N exceeds "
                    f"max_thrust {limit:.4g} N {t}")
        if why == compiled.TILT:
            return (f"tilt limit: agent {int(i) + 1}'s tilt {value:.4g} rad exceeds "
                    f"max_tilt {limit:.4g} rad {t}")
        if why == compiled.LOST:
            return (f"lost payload: the payload is {value:.4g} m from its reference "
                    f"(max_deviation {limit:.4g} m) {t}")
        return ""

    def ended(self) -> tuple[np.ndarray, np.ndarray]:
        """(terminated, truncated) per copy."""
        why = self.FLAGS[:, 0]
        return ((why != compiled.RUNNING) & (why != compiled.TRUNCATED),
                why == compiled.TRUNCATED)

    def check_action(self, a, shape) -> np.ndarray:
        a = np.asarray(a, dtype=float)
        if a.shape != shape:
            raise ValueError(f"action: expected shape {shape} (agents, 3), got {a.shape}")
        if not np.all(np.isfinite(a)):
            bad = np.argwhere(~np.isfinite(a))[0]
            raise ValueError(f"action: must be finite, got {a[tuple(bad)]} at index "
                             f"{tuple(int(b) for b in bad)}")
        return a

    def law_action(self) -> np.ndarray:
        """The normalized action (K, N, 3) that realizes the scenario's own law now: its
        command F_i (signal row under the law, ``Copies.L``) in this action space."""
        c = self.copies
        c.law_rows()
        F = c.L[:, self.col_Fcmd]
        Fh = self.Fh[:, :, None]
        if self.action == "residual":
            return np.zeros_like(F)
        if self.action == "force":
            return F / Fh - E3
        psi = c.agent[:, :, P_PSI]
        T = np.linalg.norm(F, axis=2)
        theta = np.arctan((F[..., 0] * np.cos(psi) + F[..., 1] * np.sin(psi)) / F[..., 2])
        phi = np.arcsin(np.clip((F[..., 0] * np.sin(psi) - F[..., 1] * np.cos(psi)) / T, -1, 1))
        return np.stack((T / Fh[:, :, 0] - 1.0, phi / self.max_angle, theta / self.max_angle),
                        axis=-1)

    def close(self) -> None:
        self.copies.close()
