"""The planar (3 d.o.f.) three-legged lander's environments: ``VRDPlanarLanderEnv`` and
``VRDPlanarLanderVectorEnv`` (``vrd_gym/VRDPlanarLander-v0``), their configuration
:class:`PlanarEnvConfig` and domains."""

from .config import PLANAR_INFO_KEYS, PlanarEnvConfig
from .domain import PLANAR_DOMAINS, SKID_FRICTION, SLOPE_DESIGN_LIMIT_DEG, PlanarDomain
from .env import VRDPlanarLanderEnv
from .observation import planar_observation_layout

__all__ = [
    "PLANAR_DOMAINS",
    "PLANAR_INFO_KEYS",
    "SKID_FRICTION",
    "SLOPE_DESIGN_LIMIT_DEG",
    "PlanarDomain",
    "PlanarEnvConfig",
    "VRDPlanarLanderEnv",
    "planar_observation_layout",
]
