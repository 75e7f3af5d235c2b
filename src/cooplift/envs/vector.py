"""K copies of the team as one Gymnasium vector environment, stepped by one compiled call per
core (envs/copies.py)."""

from __future__ import annotations

from typing import Optional

import numpy as np
from gymnasium import spaces
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from .team import REWARD_TERMS, Team


class TransportVectorEnv(VectorEnv):
    """``num_envs`` copies of :class:`TransportEnv`'s team (same arguments, ``threads`` for the
    cores to use), each with its own randomized parameters, stepped together. Autoreset is
    Gymnasium's default, next step: a copy whose episode ended is reset by the following
    :meth:`step`, which returns its first observation with reward 0 (its action ignored).
    Copy k draws its parameters from its own generator, spawned from the reset seed."""

    metadata = {"render_modes": [], "autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(self, scenario="thesis/4.2.5", num_envs: int = 64, rate: float = 100.0,
                 action: str = "force", threads: Optional[int] = None, **kwargs):
        if not (isinstance(num_envs, int) and num_envs >= 1):
            raise ValueError(f"num_envs: must be a positive integer, got {num_envs!r}")
        self.team = Team(scenario, num_envs, rate, action, threads=threads, **kwargs)
        n, self.num_envs = self.team.n, num_envs
        self.single_action_space = spaces.Box(-1.0, 1.0, (n, 3), np.float32)
        self.single_observation_space = spaces.Box(-np.inf, np.inf, (self.team.obs_size,),
                                                   np.float32)
        self.action_space = batch_space(self.single_action_space, num_envs)
        self.observation_space = batch_space(self.single_observation_space, num_envs)
        self._rngs: list = []
        self._autoreset = np.zeros(num_envs, dtype=bool)

    @property
    def observation_names(self) -> list[str]:
        return self.team.obs_names

    def reset(self, *, seed: Optional[int] = None, options: Optional[dict] = None):
        ss = np.random.SeedSequence(seed)
        self._rngs = [np.random.default_rng(s) for s in ss.spawn(self.num_envs)]
        values = [self.team.reset(k, self._rngs[k]) for k in range(self.num_envs)]
        self._autoreset[:] = False
        return self.team.observe(), {"observation_names": self.team.obs_names,
                                     "parameters": values}

    def step(self, actions):
        if not self._rngs:
            raise RuntimeError("call reset() before step()")
        team = self.team
        team.A[:] = team.check_action(actions, self.action_space.shape)
        team.step()
        for k in np.flatnonzero(self._autoreset):   # ended last step: a new episode instead
            team.reset(k, self._rngs[k])
        terminated, truncated = team.ended()
        reward = team.reward()
        restarted = self._autoreset.copy()
        terminated[restarted], truncated[restarted], reward[restarted] = False, False, 0.0
        self._autoreset = terminated | truncated
        info = {"t": team.copies.T.copy(),
                "reward_terms": dict(zip(REWARD_TERMS, team.TERMS.T.copy()))}
        if terminated.any():
            info["termination"] = np.array([team.reason(k) if terminated[k] else ""
                                            for k in range(self.num_envs)], dtype=object)
            info["_termination"] = terminated.copy()
        return team.observe(), reward, terminated, truncated, info

    def law_action(self) -> np.ndarray:
        """The actions (K, N, 3) that realize the scenario's own law now (policies.py)."""
        return self.team.law_action()

    def close_extras(self, **kwargs):
        self.team.close()
