"""RLlib on the lander: the environment registered with RLlib, single and batched.

:func:`register` puts an environment creator into RLlib's registry under
:data:`ENV_NAME` (the Gymnasium id, ``vrd_gym/VRDLander-v0``). RLlib's env runners call it
with the ``env_config`` of the algorithm's configuration (:class:`~vrd_gym.envs.EnvConfig`'s
keywords) and get

* the single environment (``gymnasium.make(ENV_ID, **env_config)``), which RLlib vectorises
  itself (``gym_env_vectorize_mode="sync"``, its default), or
* with ``gym_env_vectorize_mode="vector_entry_point"``, the package's native vector
  environment through the registration's ``vector_entry_point``
  (``gymnasium.make_vec(ENV_ID, num_envs, vectorization_mode="vector_entry_point")``):
  every sub-environment of an env runner stepped by one compiled call.

::

    from ray.rllib.algorithms.ppo import PPOConfig
    from vrd_gym.rllib import ENV_NAME, register

    register()
    config = (PPOConfig()
              .environment(ENV_NAME, env_config={"domain": "table5"})
              .env_runners(num_envs_per_env_runner=16,
                           gym_env_vectorize_mode="vector_entry_point"))
    algo = config.build_algo()
    algo.train()

``experiments/rllib_ppo.py`` is a complete example. RLlib (``pip install 'vrd-gym[rllib]'``)
pins its own Gymnasium (1.2.2 for Ray 2.61); the environments run on Gymnasium 1.1 and
later. Ray is imported by :func:`register` only.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import gymnasium as gym

from . import ENV_ID

__all__ = ["ENV_NAME", "env_creator", "register"]

#: The name the lander is registered under in RLlib's registry (its Gymnasium id).
ENV_NAME = ENV_ID


def env_creator(env_config: Mapping[str, Any] | None = None) -> gym.Env | gym.vector.VectorEnv:
    """The environment RLlib asks for: ``env_config`` holds the environment's keywords
    (:class:`~vrd_gym.envs.EnvConfig`'s) and, from an env runner in the
    ``vector_entry_point`` mode, ``num_envs``: then the native vector environment of that
    many landers, else the single environment."""
    kwargs = dict(env_config or {})  # (RLlib's EnvContext is a dict of the config)
    num_envs = kwargs.pop("num_envs", None)
    if num_envs is None:
        return gym.make(ENV_ID, **kwargs)
    return gym.make_vec(ENV_ID, num_envs=int(num_envs),
                        vectorization_mode=gym.VectorizeMode.VECTOR_ENTRY_POINT, **kwargs)


def register(name: str = ENV_NAME) -> str:
    """Register :func:`env_creator` with RLlib (Ray Tune's registry) as ``name``; returns the
    name to give ``AlgorithmConfig.environment``."""
    # Ray is an optional dependency (the rllib extra): imported when the adapter is used
    from ray.tune.registry import register_env  # noqa: PLC0415

    register_env(name, env_creator)
    return name
