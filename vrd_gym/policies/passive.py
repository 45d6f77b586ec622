"""The paper's passive landers as fixed policies of ``vrd_gym/VRDLander-v0``.

A passive configuration of Table 4 (a spring model, with or without the reference hinge damping
of Table 2) is an environment configuration plus a constant action: the commanded damping held
at its lowest setting (``c_min = 0``, so the hinge damping in force is the passive 0.01 N m s/rad
of Table 2, or 0 for an undamped design) and the ratchet never engaged. Nothing is controlled, so
each of them is what the paper simulates.

::

    import gymnasium as gym
    from vrd_gym.policies import make_policy

    policy = make_policy("passive-linear")
    env = gym.make("vrd_gym/VRDLander-v0", **policy.env_overrides)
    obs, _ = env.reset(seed=0)
    policy.reset()
    obs, reward, terminated, truncated, info = env.step(policy.act(obs))

The names (``vrd-gym evaluate --policies passive-vrd,passive-linear``) are registered in
:mod:`vrd_gym.policies.registry` (the group ``baselines``).
"""

from __future__ import annotations

from collections.abc import Mapping
from types import MappingProxyType
from typing import Any

import numpy as np

from ..params import SPRING_MODELS
from .base import ConstantPolicy

__all__ = ["PASSIVE_ACTION", "PLANAR_PASSIVE_ACTION", "PassiveBaseline", "PlanarPassiveBaseline",
           "passive_name", "planar_passive_name"]

#: The action of a passive lander: damper at its lowest command, ratchet free.
PASSIVE_ACTION: tuple[float, float] = (-1.0, -1.0)
#: The same for the planar lander's four channels (leg 1's damper and ratchet, legs 2-3's).
PLANAR_PASSIVE_ACTION: tuple[float, float, float, float] = (-1.0, -1.0, -1.0, -1.0)

_SPRING_LABELS = {
    "linear": "linear spring (Eq 25)",
    "preloaded-zero-stiffness": "preloaded spring with zero stiffness (Eq 26, k = 0)",
    "preloaded": "preloaded spring (Eq 26)",
    "vrd": "VRD, the synthesised drum (Sec 3.1)",
    "vrd-eq27": "VRD as the Eq 27 approximation",
}


def passive_name(spring: str, damped: bool) -> str:
    """The registered name of the passive design of a leg: ``passive-SPRING``, with
    ``-undamped`` for the design without Table 2's hinge damping."""
    return f"passive-{spring}" + ("" if damped else "-undamped")


class PassiveBaseline(ConstantPolicy):
    """One passive configuration: a spring model, damped or not, and the passive action.

    Args:
        spring: one of :data:`vrd_gym.SPRING_MODELS` (Table 4's springs with their fitted
            parameters; ``vrd`` the synthesised drum, ``vrd-eq27`` its Eq 27 approximation).
        damped: True for the reference hinge damping of Table 2 (0.01 N m s/rad), False for
            none.

    Its name is :func:`passive_name` of the two.
    """

    def __init__(self, spring: str, damped: bool = True):
        if spring not in SPRING_MODELS:
            raise ValueError(f"spring = {spring!r} is not one of {', '.join(SPRING_MODELS)}")
        what = "hinge damping 0.01 N m s/rad" if damped else "no hinge damping"
        super().__init__(PASSIVE_ACTION, name=passive_name(spring, damped), kind="passive",
                         description=f"{_SPRING_LABELS.get(spring, spring)}, {what}")
        self.spring = spring
        self.damped = bool(damped)

    @property
    def env_overrides(self) -> Mapping[str, Any]:
        # The damping-only mode keeps the ratchet free whatever the action says.
        return MappingProxyType(
            {"spring": self.spring, "damped": self.damped, "action_mode": "damping"}
        )


def planar_passive_name(spring: str, damped: bool) -> str:
    """The registered name of a passive design on the planar lander,
    ``planar-passive-SPRING`` (``-undamped`` without Table 2's hinge damping)."""
    return "planar-" + passive_name(spring, damped)


class PlanarPassiveBaseline(PassiveBaseline):
    """A passive design on every leg of the planar lander (``vrd_gym/VRDPlanarLander-v0``):
    the dampers at their lowest command (``c_min = 0``: the passive hinge damping alone) and
    the ratchets free, as :class:`PassiveBaseline` on the first lander. With ``c_min = 0`` the
    damper's lag has nothing to follow, so the landing is the passive one exactly."""

    def __init__(self, spring: str, damped: bool = True):
        super().__init__(spring, damped)
        self.action = np.asarray(PLANAR_PASSIVE_ACTION, dtype=np.float64)
        self.name = planar_passive_name(spring, damped)
