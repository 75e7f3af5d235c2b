"""Baselines as policies: the scenario's own law (the thesis's, (3.1), (4.2), (4.16)-(4.22),
(5.19)) acting through an environment's action space."""

from __future__ import annotations


class LawPolicy:
    """The scenario's law as a policy of ``env`` (TransportEnv, TransportVectorEnv or
    TransportParallelEnv): the action that makes each agent's command the law's command at
    the current state, the estimators running inside the plant as in a scenario run. Held
    over the control period, so the run converges to ``cl.simulate``'s continuous loop as
    the rate grows (at first order: docs/envs.md). Any built-in law is a policy this way:
    choose it with the environment's ``law`` (or ``overrides``)."""

    def __init__(self, env):
        self.env = getattr(env, "unwrapped", env)

    def __call__(self, observation=None):
        return self.env.law_action()
