"""Gymnasium environments of the VRD lander: ``VRDLanderEnv`` and ``VRDLanderVectorEnv``.

Registered by ``import vrd_gym`` as ``vrd_gym/VRDLander-v0`` (``gymnasium.make``) with the
vector environment as its ``vector_entry_point`` (``gymnasium.make_vec``).
"""

from .domain import BODIES, DOMAINS, TABLE5_RANGES, Domain
from .lander import VRDLanderEnv
from .vector import VRDLanderVectorEnv

__all__ = ["BODIES", "DOMAINS", "TABLE5_RANGES", "Domain", "VRDLanderEnv", "VRDLanderVectorEnv"]
