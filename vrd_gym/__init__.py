"""vrd-gym: soft landing of a small lander with Variable Radius Drum legs.

The physics core (``vrd_gym.params``, ``vrd_gym.physics``) reproduces the one-third lander model
of Seriani, "A New Mechanism for Soft Landing in Robotic Space Exploration"; the simulation layer
(``vrd_gym.simulation``) steps batches of landers; the environments (``vrd_gym.envs``) are
registered with Gymnasium as ``vrd_gym/VRDLander-v0`` when this package is imported; the
policies (``vrd_gym.policies``: passive designs, heuristics, trained agents, the oracle, and
``rollout``) act in them, and the benchmark (``vrd_gym.benchmark``) compares them.
``docs/architecture.md`` maps the rooms.
"""

import importlib
from typing import Any

import gymnasium as _gym

from .params import GRAVITY_PRESETS, SPRING_MODELS, LanderParams
from .simulation import DropResult, LanderBatch, SimulationError, simulate_batch, simulate_drop

__version__ = "0.1.0"

#: The Gymnasium id of the landing environment.
ENV_ID = "vrd_gym/VRDLander-v0"
#: The Gymnasium id of the planar (three-legged, sloping ground) landing environment.
PLANAR_ENV_ID = "vrd_gym/VRDPlanarLander-v0"

# Registered lazily by entry-point strings, so that importing the package stays cheap.
if ENV_ID not in _gym.registry:
    _gym.register(
        id=ENV_ID,
        entry_point="vrd_gym.envs.lander:VRDLanderEnv",
        vector_entry_point="vrd_gym.envs.vector:VRDLanderVectorEnv",
        max_episode_steps=1500,  # = vrd_gym.envs._config.DEFAULT_MAX_EPISODE_STEPS
    )
if PLANAR_ENV_ID not in _gym.registry:
    _gym.register(
        id=PLANAR_ENV_ID,
        entry_point="vrd_gym.envs.planar.env:VRDPlanarLanderEnv",
        vector_entry_point="vrd_gym.envs.planar.vector:VRDPlanarLanderVectorEnv",
        max_episode_steps=1500,  # = vrd_gym.envs.planar.config.DEFAULT_PLANAR_MAX_EPISODE_STEPS
    )

__all__ = [
    "ENV_ID",
    "GRAVITY_PRESETS",
    "PLANAR_ENV_ID",
    "SPRING_MODELS",
    "DropResult",
    "LanderBatch",
    "LanderParams",
    "SimulationError",
    "VRDLanderEnv",
    "VRDLanderVectorEnv",
    "__version__",
    "simulate_batch",
    "simulate_drop",
]


#: The rooms above the simulation, imported on first use (``vrd_gym.sb3.make_vec_env`` after
#: ``import vrd_gym``), so that importing the package stays cheap and never imports their
#: optional dependencies.
_LAZY_MODULES = ("envs", "policies", "benchmark", "sb3")


def __getattr__(name: str) -> Any:
    # The environment classes and the upper rooms are imported on first use only.
    if name in ("VRDLanderEnv", "VRDLanderVectorEnv"):
        from . import envs  # noqa: PLC0415 (lazy: gymnasium is imported on first use)

        return getattr(envs, name)
    if name in _LAZY_MODULES:
        return importlib.import_module(f"{__name__}.{name}")
    raise AttributeError(f"module 'vrd_gym' has no attribute {name!r}")
