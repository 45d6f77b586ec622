"""Gymnasium environments of the VRD lander: ``VRDLanderEnv`` and ``VRDLanderVectorEnv``.

Registered by ``import vrd_gym`` as ``vrd_gym/VRDLander-v0`` (``gymnasium.make``) with the
vector environment as its ``vector_entry_point`` (``gymnasium.make_vec``). Their settings are
one :class:`EnvConfig` (``config=``) or the same keywords; the observation's channels by name
are an :class:`ObservationLayout` (``env.observation_layout``). :data:`AnyEnvConfig` is the
configuration of either lander (the planar one's is
:class:`~vrd_gym.envs.planar.PlanarEnvConfig`): what a policy or the benchmark takes.
"""

from typing import TypeAlias

from ._config import EnvConfig
from .domain import BODIES, DOMAINS, TABLE5_RANGES, Domain
from .lander import VRDLanderEnv
from .observation import Channel, ObservationLayout, lander_observation_layout
from .planar import PlanarEnvConfig
from .vector import VRDLanderVectorEnv

#: The configuration of either lander's environments.
AnyEnvConfig: TypeAlias = EnvConfig | PlanarEnvConfig

__all__ = [
    "AnyEnvConfig",
    "BODIES",
    "DOMAINS",
    "TABLE5_RANGES",
    "Channel",
    "Domain",
    "EnvConfig",
    "ObservationLayout",
    "VRDLanderEnv",
    "VRDLanderVectorEnv",
    "lander_observation_layout",
]
