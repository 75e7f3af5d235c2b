"""Learning environments on the compiled core (docs/envs.md): the team as one Gymnasium
environment (:class:`TransportEnv`, registered as ``cooplift/Transport-v0``), one PettingZoo
agent per quadcopter (:class:`TransportParallelEnv`), K copies stepped in one compiled call
per core (:class:`TransportVectorEnv`), and the scenario's own law as a policy
(:class:`LawPolicy`). Needs the ``envs`` extra (gymnasium, pettingzoo)."""

from gymnasium.envs.registration import register, registry

from .parallel import TransportParallelEnv
from .policies import LawPolicy
from .team import ACTIONS, REWARD_TERMS, REWARD_WEIGHTS
from .transport import TransportEnv
from .vector import TransportVectorEnv

__all__ = ["ACTIONS", "LawPolicy", "REWARD_TERMS", "REWARD_WEIGHTS", "TransportEnv",
           "TransportParallelEnv", "TransportVectorEnv"]

if "cooplift/Transport-v0" not in registry:
    register(id="cooplift/Transport-v0", entry_point="cooplift.envs.transport:TransportEnv")
