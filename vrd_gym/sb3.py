"""stable-baselines3 on the batched lander: :func:`make_vec_env`.

``make_vec_env(n_envs)`` returns a stable-baselines3 ``VecEnv`` whose ``n_envs`` landers are
stepped by one compiled call per step (a :class:`~vrd_gym.envs.vector.VRDLanderVectorEnv` in
same-step autoreset mode underneath), with stable-baselines3's conventions: ``step`` returns
``(obs, rewards, dones, infos)``, a finished sub-environment is reset in the same step and its
last observation is ``infos[i]["terminal_observation"]``, ``infos[i]["TimeLimit.truncated"]``
tells a time limit from a real end, and the episode's metrics are in ``infos[i]`` as well.

stable-baselines3 (and so torch) is imported only when :func:`make_vec_env` is called, and
this module only on first use of ``vrd_gym.sb3``::

    from stable_baselines3 import PPO
    import vrd_gym

    venv = vrd_gym.sb3.make_vec_env(8, seed=0)
    # or
    from vrd_gym.sb3 import make_vec_env

    venv = make_vec_env(8, seed=0, domain="table5")
    # or, with the settings as one object:
    venv = make_vec_env(8, seed=0, config=EnvConfig(domain="table5"))
    PPO("MlpPolicy", venv).learn(100_000)

``make_planar_vec_env`` is the same for the planar lander (``vrd_gym/VRDPlanarLander-v0``).
"""

from __future__ import annotations

import functools
from collections.abc import Sequence
from typing import Any

import numpy as np
from gymnasium.vector import AutoresetMode

from .envs._config import EnvConfig
from .envs.planar.config import PlanarEnvConfig
from .envs.planar.vector import VRDPlanarLanderVectorEnv
from .envs.vector import VRDLanderVectorEnv

__all__ = ["make_planar_vec_env", "make_vec_env"]


@functools.lru_cache(maxsize=2)
def _adapter_class(vector_env_class: type = VRDLanderVectorEnv) -> type:
    """The stable-baselines3 ``VecEnv`` class over one of the package's native vector
    environments (the lander's, or the planar lander's)."""
    # stable-baselines3 (and torch) are optional dependencies: imported on use only
    from stable_baselines3.common.vec_env.base_vec_env import VecEnv  # noqa: PLC0415

    class VRDLanderSB3VecEnv(VecEnv):
        """A stable-baselines3 ``VecEnv`` over one native vector environment."""

        def __init__(self, n_envs: int, **env_kwargs: Any):
            env_kwargs.pop("autoreset_mode", None)
            self.venv = vector_env_class(
                n_envs, autoreset_mode=AutoresetMode.SAME_STEP, **env_kwargs
            )
            self.render_mode = self.venv.render_mode
            super().__init__(
                n_envs, self.venv.single_observation_space, self.venv.single_action_space
            )
            self._actions: np.ndarray | None = None

        # -------------------------------------------------------------- VecEnv API --
        def reset(self) -> np.ndarray:
            seeds = self._seeds
            seed: Any = None if all(s is None for s in seeds) else list(seeds)
            options = self._options[0] if self._options and self._options[0] else None
            obs, _ = self.venv.reset(seed=seed, options=options)
            self._reset_seeds()
            self._reset_options()
            self.reset_infos = [{} for _ in range(self.num_envs)]
            return obs

        def step_async(self, actions: np.ndarray) -> None:
            self._actions = actions

        def step_wait(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[dict[str, Any]]]:
            if self._actions is None:
                raise RuntimeError("step_wait() before step_async()")
            obs, rew, term, trunc, info = self.venv.step(self._actions)
            dones = term | trunc
            infos: list[dict[str, Any]] = [{} for _ in range(self.num_envs)]
            if dones.any():
                final_obs = info["final_obs"]
                final_info = info["final_info"]
                for i in np.flatnonzero(dones).tolist():
                    d = {k: v[i] for k, v in final_info.items() if not k.startswith("_")}
                    d["terminal_observation"] = final_obs[i]
                    d["TimeLimit.truncated"] = bool(trunc[i] and not term[i])
                    infos[i] = d
            return obs, rew.astype(np.float32), dones, infos

        def close(self) -> None:
            self.venv.close()

        # A sub-environment is the vector environment's (``VRDLanderVectorEnv.call``): its own
        # params, np_random, state, spaces, render() and episode_info(), the attributes set
        # on it, and the settings all share.
        def get_attr(self, attr_name: str, indices: Any = None) -> list[Any]:
            return [self.venv._sub_attr(i, attr_name) for i in self._indices(indices)]

        def set_attr(self, attr_name: str, value: Any, indices: Any = None) -> None:
            self.venv._set_sub_attr(attr_name, {i: value for i in self._indices(indices)})

        def env_method(self, method_name: str, *method_args: Any, indices: Any = None,
                       **method_kwargs: Any) -> list[Any]:
            return [self.venv._sub_attr(i, method_name)(*method_args, **method_kwargs)
                    for i in self._indices(indices)]

        def env_is_wrapped(self, wrapper_class: type, indices: Any = None) -> list[bool]:
            # the sub-environments are rows of one batch: no Gymnasium wrapper is around them
            return [False for _ in self._indices(indices)]

        def get_images(self) -> Sequence[np.ndarray | None]:
            frames = self.venv.render()
            return list(frames) if frames is not None else [None] * self.num_envs

        def _indices(self, indices: Any) -> list[int]:
            """``indices`` (None: all, an int, or an iterable of ints) as sub-environment
            numbers, negative ones counted from the end; an IndexError names one out of
            range."""
            every = range(self.num_envs)
            picked = self._get_indices(indices)
            try:
                return [every[i] for i in picked]
            except IndexError:
                raise IndexError(f"indices {list(self._get_indices(indices))} must be within "
                                 f"[-{self.num_envs}, {self.num_envs})") from None
            except TypeError:
                raise TypeError(f"indices must be None, an int or ints; got {indices!r}") \
                    from None

    VRDLanderSB3VecEnv.__name__ = VRDLanderSB3VecEnv.__qualname__ = (
        "VRDLanderSB3VecEnv" if vector_env_class is VRDLanderVectorEnv
        else "VRDPlanarLanderSB3VecEnv")
    return VRDLanderSB3VecEnv


def make_vec_env(n_envs: int, seed: int | None = None, *, config: EnvConfig | None = None,
                 **env_kwargs: Any) -> Any:
    """A stable-baselines3 ``VecEnv`` of ``n_envs`` landers on the batched kernel.

    ``seed`` seeds sub-environment ``i`` with ``seed + i`` at the first reset (as
    stable-baselines3's own ``make_vec_env`` does); the environment's settings are ``config``
    (a :class:`~vrd_gym.envs.EnvConfig`) or ``env_kwargs``, the arguments of
    :class:`~vrd_gym.envs.lander.VRDLanderEnv` (not both), and ``env_kwargs`` also takes
    ``parallel`` of the vector environment. The result is wrapped in ``VecMonitor``, so that
    training logs the episode returns and lengths.
    """
    # stable-baselines3 (and torch) are optional dependencies: imported on use only
    from stable_baselines3.common.vec_env import VecMonitor  # noqa: PLC0415

    venv = _adapter_class()(n_envs, config=config, **env_kwargs)
    if seed is not None:
        venv.seed(seed)
    return VecMonitor(venv)


def make_planar_vec_env(n_envs: int, seed: int | None = None, *,
                        config: PlanarEnvConfig | None = None, **env_kwargs: Any) -> Any:
    """:func:`make_vec_env` for the planar lander, ``vrd_gym/VRDPlanarLander-v0``: a
    stable-baselines3 ``VecEnv`` (in ``VecMonitor``) over one
    :class:`~vrd_gym.envs.planar.vector.VRDPlanarLanderVectorEnv`; ``config`` a
    :class:`~vrd_gym.envs.planar.PlanarEnvConfig` or ``env_kwargs`` its arguments."""
    # stable-baselines3 (and torch) are optional dependencies: imported on use only
    from stable_baselines3.common.vec_env import VecMonitor  # noqa: PLC0415

    venv = _adapter_class(VRDPlanarLanderVectorEnv)(n_envs, config=config, **env_kwargs)
    if seed is not None:
        venv.seed(seed)
    return VecMonitor(venv)
