"""The team as one Gymnasium environment: ``cooplift/Transport-v0``."""

from __future__ import annotations

from typing import Optional

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.error import ResetNeeded

from .team import Team


class TransportEnv(gym.Env):
    """A team of quadcopters carrying a payload, controlled at ``rate`` Hz (docs/envs.md).

    ``scenario``: a built-in name (``"thesis/4.2.5"``), a TOML path or a Scenario, with
    ``overrides`` by path. Between actions the plant is integrated with the scenario's method
    (its step shortened to divide the control period) and the action held; the attitude
    loop runs inside at every stage. ``action``: ``"force"`` (each agent's desired force, the
    input of the force-to-attitude map (3.4)-(3.8)), ``"thrust_attitude"`` (collective thrust,
    roll and pitch), or ``"residual"`` (added to the scenario's law, or to ``law``), each an
    (N, 3) array normalized as envs/team.ACTIONS says. ``reward``: weights of the terms of
    envs/team.REWARD_TERMS. ``randomize``: a list of sweep-spec parameter tables drawn at each
    reset. An episode terminates on divergence (a failure the kernel reports), a thrust
    above ``max_thrust`` (default 3 hover thrusts), a tilt above ``max_tilt`` (rad) or the
    payload lost (``max_deviation`` m from its reference), and is truncated at the
    scenario's ``simulation.t_final``.
    """

    metadata = {"render_modes": []}

    def __init__(self, scenario="thesis/4.2.5", rate: float = 100.0, action: str = "force",
                 law: Optional[str] = None, reward: Optional[dict] = None, randomize=None,
                 overrides: Optional[dict] = None, max_thrust: Optional[float] = None,
                 max_tilt: float = 1.0, max_deviation: float = 2.0,
                 residual_scale: float = 0.2, max_angle: float = 0.5,
                 render_mode: Optional[str] = None):
        self.team = Team(scenario, 1, rate, action, law, reward, randomize, overrides,
                         max_thrust, max_tilt, max_deviation, residual_scale, max_angle)
        n = self.team.n
        self.render_mode = render_mode
        self.action_space = spaces.Box(-1.0, 1.0, (n, 3), np.float32)
        self.observation_space = spaces.Box(-np.inf, np.inf, (self.team.obs_size,), np.float32)
        self._done: Optional[str] = "call reset() before step()"

    @property
    def observation_names(self) -> list[str]:
        return self.team.obs_names

    @property
    def t(self) -> float:
        return float(self.team.copies.T[0])

    def reset(self, *, seed: Optional[int] = None, options: Optional[dict] = None):
        super().reset(seed=seed)
        values = self.team.reset(0, self.np_random)
        self._done = None
        return self.team.observe()[0], {"observation_names": self.team.obs_names, "t": 0.0,
                                        "parameters": dict(values)}

    def step(self, action):
        if self._done is not None:
            raise ResetNeeded(f"step after the episode ended ({self._done}): call reset()")
        team = self.team
        team.A[0] = team.check_action(action, self.action_space.shape)
        team.step()
        terminated, truncated = team.ended()
        info = {"t": self.t, "reward_terms": team.terms(0)}
        if terminated[0]:
            info["termination"] = self._done = team.reason(0)
        elif truncated[0]:
            self._done = "truncated at simulation.t_final"
        return (team.observe()[0], float(team.reward()[0]), bool(terminated[0]),
                bool(truncated[0]), info)

    def law_action(self) -> np.ndarray:
        """The action that realizes the scenario's own law at the current state (policies.py)."""
        return self.team.law_action()[0]

    def close(self):
        self.team.close()
