"""One PettingZoo agent per quadcopter, each seeing what the thesis lets it measure."""

from __future__ import annotations

import functools
from typing import Optional

import numpy as np
from gymnasium import spaces
from gymnasium.error import ResetNeeded
from gymnasium.utils import seeding
from pettingzoo import ParallelEnv

from .team import Team, float32

#: Per-agent reward terms (each <= 0) and their default weights; ``team`` weighs the shared
#: reward of TransportEnv (its terms and weights: ``reward``).
AGENT_WEIGHTS = {"velocity": 1.0, "squeeze": 0.1, "effort": 0.01, "team": 1.0}


class TransportParallelEnv(ParallelEnv):
    """The team of :class:`TransportEnv` (same arguments) with quadcopter i as agent
    ``quad_i`` (i from 1), acting on its own row of the action.

    Agent i observes only what it measures in the thesis's decentralized laws: the reference
    v^d, its own position relative to its reference x_i(0) + int v^d dt, velocity, attitude
    and rates (PD loop), its measured contact force f_i, its mass estimate (estimation laws)
    and its neighbours' estimates over the consensus graph (4.16) (padded with zeros to the
    largest neighbourhood). Its reward is ``agent_reward`` weights times -|x_i' - v^d|^2,
    -|f_i - f_i^d|^2 / F_share^2 and -((T_i - F_h,i) / F_h,i)^2, plus ``team`` times the
    shared reward of the payload (TransportEnv's)."""

    metadata = {"name": "cooplift_transport_v0", "render_modes": []}

    def __init__(self, scenario="thesis/4.2.5", rate: float = 100.0, action: str = "force",
                 agent_reward: Optional[dict] = None, **kwargs):
        self.team = t = Team(scenario, 1, rate, action, **kwargs)
        self.weights = dict(AGENT_WEIGHTS)
        for k, w in (agent_reward or {}).items():
            if k not in AGENT_WEIGHTS:
                raise ValueError(f"agent_reward: unknown term {k!r} (terms: "
                                 f"{', '.join(AGENT_WEIGHTS)})")
            self.weights[k] = float(w)
        n, lay, c = t.n, t.copies.layout, t.copies
        self.possible_agents = [f"quad_{i + 1}" for i in range(n)]
        self.agents: list[str] = []
        self.render_mode = None
        sl = lay.slices()
        m, w = c.Y.shape[1], c.S.shape[1]
        zero = m + w   # the padding slot of the gathered vector [Y, S, 0]
        neighbours = [[] for _ in range(n)]
        if c.p.adaptive is not None:
            ad = c.p.adaptive
            for i in range(n):
                neighbours[i] = [int(j) for j in ad.indices[ad.indptr[i]:ad.indptr[i + 1]]
                                 if j != i]
        degree = max(len(nb) for nb in neighbours)
        share = t.scenario.payload.mass * t.scenario.simulation.gravity / n
        rows, scales, self.observation_names = [], [], {}
        for i, name in enumerate(self.possible_agents):
            cols, sc, names = [], [], []

            def add(idx, scale, label):
                idx = np.atleast_1d(idx)
                cols.extend(idx.tolist())
                sc.extend([scale] * idx.size)
                names.extend([label] if idx.size == 1 else
                             [f"{label}[{j}]" for j in range(idx.size)])

            add(t.col_vd + m, 1.0, "v_d")
            add(lay.index("x", i), 1.0, "x - x_ref")
            add(lay.index("v", i), 1.0, "v")
            if "Phi" in sl:
                add(lay.index("Phi", i), 1.0, "Phi")
                add(lay.index("Phi_rate", i), 0.1, "Phi_rate / 10")
            add(t.col_fm[i] + m, 1.0 / share, f"f_meas / {share:.4g}")
            if "M_hat" in sl:
                M = t.scenario.payload.mass / n
                add(lay.index("M_hat", i), 1.0 / M, f"M_hat / {M:.4g}")
                for j in range(degree):
                    add(lay.index("M_hat", neighbours[i][j]) if j < len(neighbours[i])
                        else zero, 1.0 / M, f"neighbour {j + 1} M_hat / {M:.4g}")
            rows.append(cols)
            scales.append(sc)
            self.observation_names[name] = names
        self._gather = np.array(rows)
        self._scale = np.array(scales)
        self._i_x = np.array([lay.index("x", i) for i in range(n)])
        self._i_v = np.array([lay.index("v", i) for i in range(n)])
        self._buf = np.zeros(zero + 1)   # [Y, S, 0]
        d = self._gather.shape[1]
        self._obs_space = spaces.Box(-np.inf, np.inf, (d,), np.float32)
        self._act_space = spaces.Box(-1.0, 1.0, (3,), np.float32)
        self._np_random = None
        self._done: Optional[str] = "call reset() before step()"

    @functools.lru_cache(maxsize=None)
    def observation_space(self, agent):
        return self._obs_space

    @functools.lru_cache(maxsize=None)
    def action_space(self, agent):
        return self._act_space

    def _observe(self) -> dict:
        c, t = self.team.copies, self.team
        m, w = c.Y.shape[1], c.S.shape[1]
        b = self._buf
        b[:m], b[m:m + w] = c.Y[0], c.S[0]
        o = b[self._gather]
        o[:, 3:6] -= c.Y0[0, self._i_x] + t.D[0]   # x_i - x_i(0) - int v^d dt (after v_d)
        o *= self._scale
        o = float32(o)
        return {a: o[i] for i, a in enumerate(self.possible_agents)}

    def reset(self, seed: Optional[int] = None, options: Optional[dict] = None):
        if seed is not None or self._np_random is None:
            self._np_random, _ = seeding.np_random(seed)
        values = self.team.reset(0, self._np_random)
        self.agents = list(self.possible_agents)
        self._done = None
        infos = {a: {"observation_names": self.observation_names[a], "parameters": values}
                 for a in self.agents}
        return self._observe(), infos

    def step(self, actions: dict):
        if self._done is not None:
            raise ResetNeeded(f"step after the episode ended ({self._done}): call reset()")
        t = self.team
        for a in self.agents:
            if a not in actions:
                raise ValueError(f"actions: no action for {a}")
            if np.shape(actions[a]) != (3,):
                raise ValueError(f"actions[{a!r}]: expected shape (3,), got "
                                 f"{np.shape(actions[a])}")
        t.A[0] = t.check_action(np.stack([np.asarray(actions[a], dtype=float)
                                          for a in self.agents]), (t.n, 3))
        t.step()
        terminated, truncated = t.ended()
        c, n = t.copies, t.n
        team = float(t.reward()[0])
        share = c.M_c[0] * c.p.core.g / n
        v_d = c.S[0, t.col_vd]
        f_d = c.S[0, t.col_sq]
        f_d[:, 2] += c.S[0, t.col_shape] * share
        terms = {"velocity": -np.sum((c.Y[0, self._i_v] - v_d) ** 2, axis=1),
                 "squeeze": -np.sum(((c.S[0, t.col_f] - f_d) / share) ** 2, axis=1),
                 "effort": -((c.S[0, t.col_T] - t.Fh[0]) / t.Fh[0]) ** 2}
        wt = self.weights
        rewards = {a: float(sum(wt[k] * terms[k][i] for k in terms) + wt["team"] * team)
                   for i, a in enumerate(self.agents)}
        reason = t.reason(0) if terminated[0] else ""
        infos = {a: {"t": float(c.T[0]), "reward_terms": {k: float(v[i]) for k, v in
                                                          terms.items()} | {"team": team}}
                 for i, a in enumerate(self.agents)}
        if reason:
            for a in infos:
                infos[a]["termination"] = reason
        obs = self._observe()
        terminations = {a: bool(terminated[0]) for a in self.agents}
        truncations = {a: bool(truncated[0]) for a in self.agents}
        if terminated[0] or truncated[0]:
            self._done = reason or "truncated at simulation.t_final"
            self.agents = []
        return obs, rewards, terminations, truncations, infos

    def law_action(self) -> dict:
        """Each agent's action that realizes the scenario's own law now (policies.py)."""
        a = self.team.law_action()[0]
        return {name: a[i] for i, name in enumerate(self.possible_agents)}

    def close(self):
        self.team.close()
