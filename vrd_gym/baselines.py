"""The paper's passive landers as fixed policies of ``vrd_gym/VRDLander-v0``.

A passive configuration of Table 4 (a spring model, with or without the reference hinge damping
of Table 2) is an environment configuration plus a constant action: the commanded damping held
at its lowest setting (``c_min = 0``, so the hinge damping in force is the passive 0.01 N m s/rad
of Table 2, or 0 for an undamped design) and the ratchet never engaged. Nothing is controlled, so
each of them is what the paper simulates.

::

    import gymnasium as gym
    from vrd_gym.baselines import get_baseline

    policy = get_baseline("passive-linear")
    env = gym.make("vrd_gym/VRDLander-v0", **policy.env_kwargs)
    obs, _ = env.reset(seed=0)
    policy.reset()
    obs, reward, terminated, truncated, info = env.step(policy.act(obs))

The names (``vrd-gym evaluate --policies passive-vrd,passive-linear``) are the keys of
:data:`BASELINES`. This module also defines :class:`Policy`, the interface every policy of
:mod:`vrd_gym.evaluation` follows (baselines, :mod:`vrd_gym.heuristics`, trained agents).
"""

from __future__ import annotations

from collections.abc import Mapping
from types import MappingProxyType
from typing import Any

import numpy as np

__all__ = [
    "BASELINES",
    "ConstantPolicy",
    "PassiveBaseline",
    "Policy",
    "baseline_names",
    "get_baseline",
]

#: The action of a passive lander: damper at its lowest command, ratchet free.
PASSIVE_ACTION: tuple[float, float] = (-1.0, -1.0)


class Policy:
    """A policy of the lander environment acting on batches of observations.

    ``act(obs)`` takes one observation ``(obs_dim,)`` or a batch ``(n, obs_dim)`` and returns
    the action(s) ``(2,)`` or ``(n, 2)`` in the environment's action space ``[-1, 1]^2``
    (component 0 the damping command, component 1 the ratchet command, engaged while > 0).
    A policy may keep state across the steps of an episode; ``reset(n)`` starts ``n`` new
    episodes (call it before the first step of every episode, with the batch size).

    Attributes:
        name: the name a user types (``vrd-gym evaluate --policies NAME``).
        kind: ``"passive"``, ``"heuristic"`` or ``"agent"``.
        env_kwargs: environment arguments the policy needs (its spring model, the passive
            damping, an agent's observation options); they override the scenario's.
        description: one line for reports.
    """

    name: str = "policy"
    kind: str = "heuristic"
    description: str = ""

    @property
    def env_kwargs(self) -> Mapping[str, Any]:
        return MappingProxyType({})

    def reset(self, n: int = 1) -> None:
        """Start ``n`` new episodes (one per row of the next observation batches)."""

    def act(self, obs: np.ndarray) -> np.ndarray:
        """The action(s) for ``obs`` (one observation or a batch of them)."""
        raise NotImplementedError

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        return self.act(obs)

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.name!r})"


class ConstantPolicy(Policy):
    """The same action at every step: ``(damping command, ratchet command)`` in [-1, 1]."""

    def __init__(self, action: tuple[float, float] = PASSIVE_ACTION, name: str = "constant",
                 kind: str = "heuristic", description: str = ""):
        a = np.asarray(action, dtype=np.float64)
        if a.shape != (2,) or not np.all(np.isfinite(a)):
            raise ValueError(f"action must be two finite numbers; got {action!r}")
        self.action = a
        self.name = name
        self.kind = kind
        self.description = description

    def act(self, obs: np.ndarray) -> np.ndarray:
        obs = np.asarray(obs)
        if obs.ndim == 1:
            return self.action.copy()
        return np.tile(self.action, (obs.shape[0], 1))


class PassiveBaseline(ConstantPolicy):
    """One passive configuration: a spring model, damped or not, and the passive action.

    Args:
        name: its name (a key of :data:`BASELINES`).
        spring: one of :data:`vrd_gym.SPRING_MODELS` (Table 4's springs with their fitted
            parameters; ``vrd`` the synthesised drum, ``vrd-eq27`` its Eq 27 approximation).
        damped: True for the reference hinge damping of Table 2 (0.01 N m s/rad), False for
            none.
        description: one line for reports.
    """

    def __init__(self, name: str, spring: str, damped: bool, description: str):
        super().__init__(PASSIVE_ACTION, name=name, kind="passive", description=description)
        self.spring = spring
        self.damped = damped

    @property
    def env_kwargs(self) -> Mapping[str, Any]:
        # The damping-only mode keeps the ratchet free whatever the action says.
        return MappingProxyType(
            {"spring": self.spring, "damped": self.damped, "action_mode": "damping"}
        )


_SPRING_LABELS = {
    "linear": "linear spring (Eq 25)",
    "preloaded-zero-stiffness": "preloaded spring with zero stiffness (Eq 26, k = 0)",
    "preloaded": "preloaded spring (Eq 26)",
    "vrd": "VRD, the synthesised drum (Sec 3.1)",
}


def _make_baselines() -> dict[str, PassiveBaseline]:
    out: dict[str, PassiveBaseline] = {}
    for spring in ("vrd", "linear", "preloaded-zero-stiffness", "preloaded"):
        for damped in (True, False):
            name = f"passive-{spring}" + ("" if damped else "-undamped")
            what = "hinge damping 0.01 N m s/rad" if damped else "no hinge damping"
            out[name] = PassiveBaseline(name, spring, damped,
                                        f"{_SPRING_LABELS[spring]}, {what}")
    out["passive-vrd-eq27"] = PassiveBaseline(
        "passive-vrd-eq27", "vrd-eq27", True,
        "VRD as the Eq 27 approximation, hinge damping 0.01 N m s/rad")
    return out


#: Every passive configuration by name: the eight of Table 4 and the Eq 27 VRD approximation.
BASELINES: Mapping[str, PassiveBaseline] = MappingProxyType(_make_baselines())


def baseline_names() -> list[str]:
    """The names of :data:`BASELINES`, in their table order."""
    return list(BASELINES)


def get_baseline(name: str) -> PassiveBaseline:
    """The passive configuration called ``name``; ValueError lists the valid names."""
    try:
        return BASELINES[name]
    except KeyError:
        raise ValueError(
            f"unknown baseline {name!r}; valid: {', '.join(BASELINES)}"
        ) from None
