"""The interface every policy follows: :class:`Policy`, and :class:`ConstantPolicy`.

A policy acts on batches of observations of one of the package's environments and may keep
state across the steps of an episode. Its declared attributes say how the benchmark runs it:
the environment settings it needs (``env_overrides``), how many landings of a randomised case
it takes (``max_episodes``) and whether it plans with each episode's parameters
(``needs_episode_parameters``, then :meth:`Policy.plan` is called before the first step).
"""

from __future__ import annotations

import importlib
from abc import ABC, abstractmethod
from collections.abc import Mapping, Sequence
from types import MappingProxyType
from typing import Any, overload

import numpy as np
from numpy.typing import ArrayLike

from ..envs import AnyEnvConfig, EnvConfig
from ..envs.planar import PlanarEnvConfig

__all__ = ["ConstantPolicy", "Policy", "policy_from_entry_point"]


class Policy(ABC):
    """A policy acting on batches of observations.

    ``act(obs)`` takes one observation ``(obs_dim,)`` or a batch ``(n, obs_dim)`` and returns
    the action(s) ``(act_dim,)`` or ``(n, act_dim)`` in the environment's action space (for
    ``vrd_gym/VRDLander-v0``, ``[-1, 1]^2``: the damping command, then the ratchet command,
    engaged while > 0). ``reset(n)`` starts ``n`` new episodes, one per row of the coming
    observation batches (call it before the first step of every episode).

    Attributes:
        name: the name a user types (``vrd-gym evaluate --policies NAME``).
        kind: ``"passive"``, ``"heuristic"``, ``"agent"`` or ``"oracle"``.
        description: one line for reports.
        max_episodes: at most this many landings of a randomised case (the first ones: the
            same seeds as every other policy's); None: all.
        needs_episode_parameters: True for a policy that plans with each episode's parameters
            (the oracle: a bound, not a controller): a rollout calls :meth:`plan` after
            ``reset(n)``, before the first step.
    """

    name: str = "policy"
    kind: str = "heuristic"
    description: str = ""
    max_episodes: int | None = None
    needs_episode_parameters: bool = False

    @property
    def env_overrides(self) -> Mapping[str, Any]:
        """Environment settings the policy needs (``EnvConfig`` arguments: its spring model, an
        agent's observation options); they override the scenario's."""
        return MappingProxyType({})

    # either lander's configuration: the same class out as in
    @overload
    def env_config(self, base: EnvConfig) -> EnvConfig: ...
    @overload
    def env_config(self, base: PlanarEnvConfig) -> PlanarEnvConfig: ...

    def env_config(self, base: AnyEnvConfig) -> AnyEnvConfig:
        """The configuration the policy runs in: ``base`` with :attr:`env_overrides` applied."""
        overrides = dict(self.env_overrides)
        return base.replace(**overrides) if overrides else base

    def reset(self, n: int = 1) -> None:  # noqa: B027 - a stateless policy needs nothing
        """Start ``n`` new episodes (one per row of the next observation batches)."""

    def plan(self, params: Sequence[Any], config: AnyEnvConfig) -> None:  # noqa: B027
        """The coming episodes' parameters (one per row) and the configuration they run in;
        called only when :attr:`needs_episode_parameters` is True."""

    @abstractmethod
    def act(self, obs: np.ndarray) -> np.ndarray:
        """The action(s) for ``obs`` (one observation or a batch of them)."""

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        return self.act(obs)

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.name!r})"


class ConstantPolicy(Policy):
    """The same action at every step (any action dimension)."""

    def __init__(self, action: ArrayLike, name: str = "constant", kind: str = "heuristic",
                 description: str = ""):
        a = np.asarray(action, dtype=np.float64)
        if a.ndim != 1 or a.size == 0 or not np.all(np.isfinite(a)):
            raise ValueError(f"action must be a non-empty vector of finite numbers; got {action!r}")
        self.action = a
        self.name = name
        self.kind = kind
        self.description = description

    def act(self, obs: np.ndarray) -> np.ndarray:
        obs = np.asarray(obs)
        if obs.ndim == 1:
            return self.action.copy()
        return np.tile(self.action, (obs.shape[0], 1))


def policy_from_entry_point(entry_point: str, kwargs: Mapping[str, Any] | None = None) -> Policy:
    """The policy of an entry point ``"module:attr"``: a :class:`Policy` as it is, or a class or
    factory called with ``kwargs``; ValueError if it cannot be imported or gives no policy."""
    module, _, attr = entry_point.partition(":")
    try:
        obj = getattr(importlib.import_module(module), attr)
    except (ImportError, AttributeError, ValueError) as exc:
        raise ValueError(f"cannot import policy {entry_point!r}: {exc}") from None
    if not isinstance(obj, Policy) and callable(obj):
        obj = obj(**dict(kwargs or {}))
    if not isinstance(obj, Policy):
        raise ValueError(f"{entry_point!r} is not a vrd_gym.policies.Policy (nor a factory of "
                         "one)")
    return obj
