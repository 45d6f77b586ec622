"""Residual policies: a learned, bounded correction on top of a control law.

A residual policy adds the output ``u`` of a correction policy (a trained agent) to the action
of a base law (a heuristic controller such as ``constant-force``), component by component, with
a fixed bound per component::

    a = clip(a_base + scale * clip(u, -1, 1), -1, 1)        (the action space is [-1, 1]^d)

With ``u = 0`` the policy is its base law, so an agent trained this way starts level with the
law and learns only what the law gets wrong (residual policy learning, Silver et al. 2018;
Johannink et al. 2019). ``scale`` bounds the correction: for the lander's damping command a
correction of ``s`` moves the commanded damping by at most ``s (c_max - c_min) / 2``; a ratchet
scale below 1 leaves the law's ratchet as it is (its command is +-1, engaged while > 0), one
of 2 lets the agent override it either way. With ``observe_base`` the correction policy sees the
base law's action beside the observation (the law's internal state, the touchdown velocity it
planned with and the gravity it measured, shows through it).

A second kind of correction (``mode="parameter"``) acts on the law's own parameters instead of
its action: a law that declares ``correction_dim`` parameters and a ``correct(x)`` method (for
``constant-force``: the logarithm of the factor on the chassis mass it assumes, the one
parameter of the law that the landing draws and the lander does not measure) is told
``x = scale * clip(u, -1, 1)`` before each of its steps and then acts itself; ``u = 0`` is again
the law. The correction then has ``correction_dim`` components.

A ``deadband`` (>= 0, in the correction's own units: ``scale * u``) sets every component of the
correction whose magnitude is at most ``deadband`` to zero: where the correction is small (the
agent's estimate of a parameter close to the law's own) the policy is the law exactly, so it
cannot lose to the law there by the correction's noise; larger corrections pass unchanged.

The same arithmetic (:func:`residual_action`, :func:`parameter_correction`) runs in three
places, so that what was trained is what is evaluated:

* :class:`ResidualPolicy`: base law and trained correction as one :class:`Policy`, for
  :func:`~vrd_gym.policies.rollout` and the benchmark (``load_agent`` builds one from a trained
  folder whose ``run.json`` names its base);
* :func:`residual_vec_env`: a stable-baselines3 ``VecEnvWrapper`` around the batched training
  environment (:func:`vrd_gym.sb3.make_vec_env`), one base law for all its sub-environments, each
  sub-environment's row restarted when its episode ends (:meth:`HeuristicPolicy.reset_rows`);
* :class:`ResidualWrapper`: the same around one Gymnasium environment (rl-zoo3's
  ``env_wrapper``, placed before its ``FrameSkip``).

The base law acts at every control step; the correction is held over an agent's frame skip as
any action is.
"""

from __future__ import annotations

import functools
from collections.abc import Mapping, Sequence
from types import MappingProxyType
from typing import Any, Protocol, SupportsFloat, runtime_checkable

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from numpy.typing import ArrayLike

from .base import Policy, policy_from_entry_point

__all__ = [
    "DEFAULT_BASE",
    "MODES",
    "ResidualPolicy",
    "ResidualWrapper",
    "check_deadband",
    "correction_observation",
    "make_base",
    "parameter_correction",
    "residual_action",
    "residual_scale",
    "residual_vec_env",
]

#: The base law of the lander's residual agents (the ``constant-force`` heuristic).
DEFAULT_BASE = "vrd_gym.policies.heuristics:ConstantForce"

#: What a correction acts on: the law's action, or the law's parameters.
MODES: tuple[str, ...] = ("action", "parameter")


@runtime_checkable
class CorrectableLaw(Protocol):
    """A base law with parameters to correct (``mode="parameter"``): ``correct(x)`` takes
    ``(n, correction_dim)`` corrections, one row per episode."""

    correction_dim: int

    def correct(self, x: np.ndarray) -> None: ...


@runtime_checkable
class RowResettable(Protocol):
    """A base law that restarts single rows of its batch (a training batch resets its
    sub-environments one by one)."""

    def reset_rows(self, rows: np.ndarray | list[int]) -> None: ...


def _correctable(base: Policy, dim: int | None) -> CorrectableLaw | None:
    """``base`` as the law a parameter correction acts on (``dim``, from
    :func:`correction_dim`, not None), else None (``mode="action"``)."""
    return base if dim is not None and isinstance(base, CorrectableLaw) else None


def residual_scale(scale: float | Sequence[float] | np.ndarray, act_dim: int) -> np.ndarray:
    """``scale`` as one bound per action component, float64 ``(act_dim,)``: a number for every
    component or one per component, each finite and >= 0; ValueError otherwise."""
    s = np.asarray(scale, dtype=np.float64).reshape(-1)
    if s.size == 1:
        s = np.full(act_dim, float(s[0]))
    if s.shape != (act_dim,) or not np.all(np.isfinite(s)) or np.any(s < 0.0):
        raise ValueError(f"scale = {scale!r} must be a number >= 0 or {act_dim} of them (one "
                         "per action component)")
    return s


def check_deadband(deadband: float) -> float:
    """``deadband`` as a float, finite and >= 0; ValueError otherwise."""
    d = float(deadband)
    if not np.isfinite(d) or d < 0.0:
        raise ValueError(f"deadband = {deadband!r} must be a finite number >= 0")
    return d


def _deadzone(c: np.ndarray, deadband: float) -> np.ndarray:
    return np.where(np.abs(c) <= deadband, 0.0, c) if deadband > 0.0 else c


def residual_action(base_action: ArrayLike, correction: ArrayLike,
                    scale: np.ndarray, deadband: float = 0.0) -> np.ndarray:
    """``clip(base_action + c, -1, 1)`` with ``c = scale * clip(correction, -1, 1)`` and the
    components of ``c`` no larger than ``deadband`` set to 0 (float64, batch or one)."""
    c = scale * np.clip(np.asarray(correction, dtype=np.float64), -1.0, 1.0)
    return np.clip(np.asarray(base_action, dtype=np.float64) + _deadzone(c, deadband), -1.0, 1.0)


def parameter_correction(correction: ArrayLike, scale: np.ndarray,
                         deadband: float = 0.0) -> np.ndarray:
    """``scale * clip(correction, -1, 1)``, components no larger than ``deadband`` set to 0:
    what a law's ``correct`` is told (float64)."""
    c = scale * np.clip(np.asarray(correction, dtype=np.float64), -1.0, 1.0)
    return _deadzone(c, deadband)


def correction_dim(base: Policy, mode: str) -> int | None:
    """The correction's action components in ``mode`` (None: the environment's action's);
    ValueError for an unknown mode or a law without parameters to correct."""
    if mode not in MODES:
        raise ValueError(f"mode = {mode!r} is not one of {', '.join(MODES)}")
    if mode == "action":
        return None
    dim = int(getattr(base, "correction_dim", 0) or 0)
    if dim < 1 or not callable(getattr(base, "correct", None)):
        raise ValueError(f"base = {base.name!r} has no parameters to correct (no "
                         "correction_dim and correct); use mode='action'")
    return dim


def correction_observation(obs: ArrayLike, base_action: ArrayLike) -> np.ndarray:
    """What a correction with ``observe_base`` sees: the observation, then the base law's
    action (float32, along the last axis)."""
    o = np.asarray(obs, dtype=np.float32)
    a = np.asarray(base_action, dtype=np.float32).reshape(*o.shape[:-1], -1)
    return np.concatenate([o, a], axis=-1)


def make_base(base: Policy | str, kwargs: Mapping[str, Any] | None = None) -> Policy:
    """The base law: a :class:`Policy` as it is, or a new one from an entry point
    ``"module:attr"`` called with ``kwargs`` (a registered name's ``PolicySpec.entry_point`` and
    ``kwargs``). It must restart single rows (``reset_rows``): a training batch resets its
    sub-environments one by one."""
    policy = base if isinstance(base, Policy) else policy_from_entry_point(base, kwargs)
    if not callable(getattr(policy, "reset_rows", None)):
        raise ValueError(f"base = {policy.name!r} cannot restart single episodes (it has no "
                         "reset_rows); a residual base must (HeuristicPolicy does)")
    return policy


def _merged_overrides(base: Policy, correction: Policy) -> dict[str, Any]:
    merged = dict(base.env_overrides)
    for key, value in correction.env_overrides.items():
        if key in merged and merged[key] != value:
            raise ValueError(f"the base {base.name!r} runs with {key} = {merged[key]!r}, the "
                             f"correction {correction.name!r} with {value!r}")
        merged[key] = value
    return merged


class ResidualPolicy(Policy):
    """A base law plus a bounded, learned correction (see the module docstring).

    Args:
        base: the law (a :class:`Policy`, e.g. ``make_policy("constant-force")``).
        correction: the trained correction (e.g. an :class:`~vrd_gym.policies.AgentPolicy`);
            its actions are read as ``u`` in ``[-1, 1]``.
        scale: the bound of each component of the correction (a number or one per
            component, >= 0).
        observe_base: the correction sees the observation and the base's action side by side
            (``mode="action"`` only).
        mode: ``"action"`` (the correction is added to the law's action) or ``"parameter"``
            (it corrects the law's parameters, ``base.correct``).
        deadband: corrections no larger than this are dropped (see the module docstring).
        name, description: for reports (default: the correction's).

    ``env_overrides`` are the base's and the correction's together (ValueError where they
    disagree).
    """

    kind = "agent"

    def __init__(self, base: Policy, correction: Policy, scale: float | Sequence[float], *,
                 observe_base: bool = False, mode: str = "action", deadband: float = 0.0,
                 name: str | None = None, description: str | None = None):
        if not isinstance(base, Policy) or not isinstance(correction, Policy):
            raise ValueError("base and correction must be vrd_gym.policies.Policy instances")
        self.mode = mode
        self.dim = correction_dim(base, mode)
        if observe_base and mode != "action":
            raise ValueError("observe_base needs mode='action' (a parameter correction comes "
                             "before the law acts)")
        self.base = base
        self._law = _correctable(base, self.dim)
        self.correction = correction
        self.scale = residual_scale(scale, self.dim or max(int(np.size(scale)), 1))
        self.observe_base = bool(observe_base)
        self.deadband = check_deadband(deadband)
        self._env_overrides = _merged_overrides(base, correction)
        self.name = name if name is not None else correction.name
        self.description = description if description is not None else (
            f"{correction.description or correction.name} + {base.name}")

    @property
    def env_overrides(self) -> Mapping[str, Any]:
        return MappingProxyType(dict(self._env_overrides))

    def reset(self, n: int = 1) -> None:
        self.base.reset(n)
        self.correction.reset(n)

    def act(self, obs: np.ndarray) -> np.ndarray:
        if self._law is not None:  # mode "parameter"
            u = np.asarray(self.correction.act(obs), dtype=np.float64)
            self._law.correct(parameter_correction(u.reshape(-1, self._law.correction_dim),
                                                   self.scale, self.deadband))
            return np.asarray(self.base.act(obs), dtype=np.float64)
        a_base = np.asarray(self.base.act(obs), dtype=np.float64)
        if self.scale.size not in (1, a_base.shape[-1]):
            raise ValueError(f"{self.name}: {self.scale.size} correction bounds for actions of "
                             f"{a_base.shape[-1]} components")
        seen = correction_observation(obs, a_base) if self.observe_base else obs
        u = self.correction.act(seen)
        return residual_action(a_base, u, self.scale, self.deadband)


def _base_space(space: spaces.Space, act_dim: int) -> spaces.Box:
    """The observation space with the base's action appended (``observe_base``)."""
    if not isinstance(space, spaces.Box):
        raise ValueError(f"observe_base needs a Box observation space; got {space!r}")
    low = np.concatenate([space.low, -np.ones(act_dim, np.float32)]).astype(np.float32)
    high = np.concatenate([space.high, np.ones(act_dim, np.float32)]).astype(np.float32)
    return spaces.Box(low, high, dtype=np.float32)


def _check_config(base: Policy, config: Any) -> None:
    """The environment runs the settings the base needs (its spring, action mode, damping
    range, control interval); ValueError naming the settings that differ."""
    if config is None:
        return
    differ = {}
    for key, wanted in base.env_overrides.items():
        have = config.arguments.get(key)
        if key == "spring" and have is None:  # the domain's own spring
            fixed = config.domain.fixed_params  # (the planar lander's: its leg's)
            have = getattr(fixed, "spring_model", None) or fixed.leg.spring_model
        if have is not None and have != wanted:
            differ[key] = have
    if differ:
        raise ValueError(f"the base {base.name!r} needs the settings "
                         f"{dict(base.env_overrides)!r}; the environment has {differ!r}")


class ResidualWrapper(gym.Wrapper):
    """One Gymnasium environment commanded through a residual: the agent's action is the
    correction ``u``, the environment steps the base law's action plus ``scale * u``.

    For rl-zoo3, as the first entry of ``env_wrapper`` (before ``FrameSkip``, so that the base
    law acts at every control step)::

        env_wrapper:
          - vrd_gym.policies.residual.ResidualWrapper:
              base: vrd_gym.policies.heuristics:ConstantForce
              scale: [1.0, 0.0]
          - rl_zoo3.wrappers.FrameSkip:
              skip: 4

    Args:
        env: the environment (its ``unwrapped.config`` is checked against the base's needs).
        base: the law, a :class:`Policy` or an entry point ``"module:attr"``
            (:data:`DEFAULT_BASE`); ``base_kwargs`` its arguments.
        scale, observe_base, mode, deadband: see :class:`ResidualPolicy`.
    """

    def __init__(self, env: gym.Env, base: Policy | str = DEFAULT_BASE,
                 base_kwargs: Mapping[str, Any] | None = None,
                 scale: float | Sequence[float] = 1.0, observe_base: bool = False,
                 mode: str = "action", deadband: float = 0.0):
        super().__init__(env)
        self.deadband = check_deadband(deadband)
        self.base = make_base(base, base_kwargs)
        _check_config(self.base, getattr(env.unwrapped, "config", None))
        if not isinstance(env.action_space, spaces.Box):
            raise ValueError(f"a residual needs a Box action space; got {env.action_space!r}")
        act_dim = int(np.prod(env.action_space.shape))
        self.mode = mode
        self.dim = correction_dim(self.base, mode)
        self._law = _correctable(self.base, self.dim)
        if observe_base and mode != "action":
            raise ValueError("observe_base needs mode='action'")
        self.scale = residual_scale(scale, self.dim or act_dim)
        self.observe_base = bool(observe_base)
        if self.observe_base:
            self.observation_space = _base_space(env.observation_space, act_dim)
        if self.dim is not None:
            self.action_space = spaces.Box(-1.0, 1.0, (self.dim,), np.float32)
        self.base_action = np.zeros(act_dim)
        self._obs: np.ndarray | None = None

    def _seen(self, obs: np.ndarray) -> np.ndarray:
        self._obs = obs
        if self.mode == "parameter":  # the law acts once it has been corrected
            return obs
        self.base_action = np.asarray(self.base.act(obs[None]), dtype=np.float64)[0]
        return correction_observation(obs, self.base_action) if self.observe_base else obs

    def reset(self, **kwargs: Any) -> tuple[np.ndarray, dict[str, Any]]:
        obs, info = self.env.reset(**kwargs)
        self.base.reset(1)
        return self._seen(obs), info

    def step(self, action: Any) -> tuple[np.ndarray, SupportsFloat, bool, bool, dict[str, Any]]:
        if self._law is not None:  # mode "parameter"
            if self._obs is None:
                raise gym.error.ResetNeeded("call reset before step")
            u = np.asarray(action, dtype=np.float64).reshape(1, -1)
            self._law.correct(parameter_correction(u, self.scale, self.deadband))
            a = np.asarray(self.base.act(self._obs[None]), dtype=np.float64)[0]
        else:
            a = residual_action(self.base_action, action, self.scale, self.deadband)
        obs, rew, term, trunc, info = self.env.step(a)
        return self._seen(obs), rew, term, trunc, info


@functools.lru_cache(maxsize=1)
def _vec_wrapper_class() -> type:
    # stable-baselines3 is an optional dependency (the train extra): imported on use only
    from stable_baselines3.common.vec_env import VecEnvWrapper  # noqa: PLC0415
    from stable_baselines3.common.vec_env.base_vec_env import VecEnvObs  # noqa: PLC0415

    class ResidualVecEnv(VecEnvWrapper):
        """A stable-baselines3 ``VecEnv`` commanded through a residual (see
        :func:`residual_vec_env`)."""

        def __init__(self, venv: Any, base: Policy, scale: np.ndarray, observe_base: bool,
                     dim: int | None, deadband: float = 0.0):
            act_dim = int(np.prod(venv.action_space.shape))
            space = _base_space(venv.observation_space, act_dim) if observe_base else None
            actions = None if dim is None else spaces.Box(-1.0, 1.0, (dim,), np.float32)
            super().__init__(venv, observation_space=space, action_space=actions)
            if not isinstance(base, RowResettable):
                raise ValueError(f"base = {base.name!r} cannot restart single rows (no "
                                 "reset_rows); a residual base must (HeuristicPolicy does)")
            self.base = base
            self._law = _correctable(base, dim)
            self.scale = scale
            self.observe_base = observe_base
            self.dim = dim
            self.deadband = deadband
            self.base_action = np.zeros((self.num_envs, act_dim))
            self._u: np.ndarray | None = None
            self._obs: np.ndarray | None = None

        def _seen(self, obs: VecEnvObs) -> np.ndarray:
            if not isinstance(obs, np.ndarray):
                raise ValueError(f"a residual needs array observations; got {type(obs).__name__}")
            self._obs = obs
            if self.dim is not None:  # parameter mode: the law acts once corrected
                return obs
            self.base_action = np.asarray(self.base.act(obs), dtype=np.float64).reshape(
                self.num_envs, -1)
            return correction_observation(obs, self.base_action) if self.observe_base else obs

        def reset(self) -> np.ndarray:
            obs = self.venv.reset()
            self.base.reset(self.num_envs)
            return self._seen(obs)

        def step_async(self, actions: np.ndarray) -> None:
            self._u = np.asarray(actions)

        def step_wait(self) -> Any:
            if self._u is None or self._obs is None:
                raise RuntimeError("step_wait needs reset and step_async first")
            if self._law is not None:  # parameter mode
                u = np.asarray(self._u, dtype=np.float64).reshape(self.num_envs,
                                                                   self._law.correction_dim)
                self._law.correct(parameter_correction(u, self.scale, self.deadband))
                self.base_action = np.asarray(self.base.act(self._obs), dtype=np.float64)
                self.venv.step_async(self.base_action)
            else:
                self.venv.step_async(residual_action(self.base_action, self._u, self.scale,
                                                     self.deadband))
            applied = self.base_action
            obs, rew, dones, infos = self.venv.step_wait()
            if dones.any():
                ended = np.flatnonzero(dones)
                if self.observe_base:  # the last base action stands in for the terminal one's
                    for i in ended:
                        last = infos[int(i)].get("terminal_observation")
                        if last is not None:
                            infos[int(i)]["terminal_observation"] = correction_observation(
                                last, applied[int(i)])
                self.base.reset_rows(ended)  # their new episodes start with this observation
            return self._seen(obs), rew, dones, infos

    return ResidualVecEnv


def residual_vec_env(venv: Any, base: Policy | str = DEFAULT_BASE, *,
                     base_kwargs: Mapping[str, Any] | None = None,
                     scale: float | Sequence[float] = 1.0, observe_base: bool = False,
                     mode: str = "action", deadband: float = 0.0) -> Any:
    """``venv`` (a stable-baselines3 ``VecEnv`` of the lander, e.g. from
    :func:`vrd_gym.sb3.make_vec_env`, same-step autoreset) commanded through a residual: the
    agent's actions are the corrections ``u``; one base law (``base``: a :class:`Policy` or an
    entry point, ``base_kwargs`` its arguments) runs every sub-environment, each row restarted
    when its episode ends. ``scale``, ``observe_base``, ``mode`` and ``deadband``: see
    :class:`ResidualPolicy` (with ``mode="parameter"`` the agent's action space has the law's
    ``correction_dim`` components). The law's last action is ``.base_action``."""
    policy = make_base(base, base_kwargs)
    configs = venv.get_attr("config") if hasattr(venv, "get_attr") else [None]
    _check_config(policy, configs[0] if configs else None)
    dim = correction_dim(policy, mode)
    if observe_base and dim is not None:
        raise ValueError("observe_base needs mode='action'")
    act_dim = int(np.prod(venv.action_space.shape))
    return _vec_wrapper_class()(venv, policy, residual_scale(scale, dim or act_dim),
                                bool(observe_base), dim, check_deadband(deadband))
