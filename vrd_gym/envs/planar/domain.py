"""Domains of the planar lander: which :class:`~vrd_gym.params_planar.PlanarLanderParams` an
episode gets.

The mechanism is the first environment's (:mod:`vrd_gym.envs.domain`): a domain maps parameter
names to a value (fixed), a ``(low, high)`` pair (uniform) or ``{"choices": [...]}`` (a uniform
choice), drawn with the environment's generator in a fixed order at every reset. The names are
the flat ones of :meth:`PlanarLanderParams.from_flat`: the fields of the leg
(:class:`~vrd_gym.params.LanderParams`: ``gravity_m_s2``, ``ground_friction``,
``touchdown_velocity_m_s``, ...) and the planar lander's own (``slope_deg``,
``touchdown_horizontal_velocity_m_s``, ``touchdown_pitch_deg``, ``touchdown_pitch_rate_deg_s``,
``soil_model``, ``soil_restitution``, ...); leg fields are drawn first, in LanderParams' order, then
the planar ones in PlanarLanderParams' order.

The named domains (:data:`PLANAR_DOMAINS`) are documented in ``VRDPlanarLanderEnv``'s Starting
State and in ``docs/planar_env.md``.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import fields
from typing import Any

import numpy as np

from ...params import LanderParams
from ...params_planar import SOIL_MODELS, PlanarLanderParams
from ..domain import TABLE5_RANGES, DomainSpec, _convert, _DomainBase, _Entry

__all__ = [
    "LEG_FIELDS",
    "PLANAR_DOMAINS",
    "PLANAR_FIELDS",
    "SKID_FRICTION",
    "SLOPE_DESIGN_LIMIT_DEG",
    "PlanarDomain",
]

#: The steepest slope the lander is designed for [deg], either way (leg 1 or legs 2-3
#: downhill): the slope below which a window of foot friction exists, with a margin, in which
#: the lander both stands and strokes. It stands (does not slide away) from mu = tan|alpha|
#: (0.18 at 10 deg); its uphill leg strokes only below the wedge's lock (docs/model.md §10,
#: the foot sticks and the leg becomes a strut), which on a slope comes with the leg's angle to
#: the ground's normal, at about cot(|theta_0| + |alpha|) (0.39 at 10 deg, 0.29 at 15 deg;
#: the window closes at (90 deg - |theta_0|) / 2 = 15.5 deg for Table 2's leg). A vertical,
#: level touchdown with the ratchets engaged strokes and stands on +-10 deg for mu 0.2-0.38
#: and locks and tumbles from 0.42 (``python -m experiments.planar_failure_audit``,
#: docs/planar_env.md "The friction window").
SLOPE_DESIGN_LIMIT_DEG = 10.0

#: The foot friction of the sloped domains: inside the window of ``SLOPE_DESIGN_LIMIT_DEG``
#: (above tan 10 deg = 0.176, below the uphill leg's lock, about 0.385), the friction of a
#: smooth foot pad or skid. Higher friction (a regolith's internal friction, 0.5-0.8) would lock
#: the uphill leg on most slopes, and every policy would tumble alike.
SKID_FRICTION: tuple[float, float] = (0.2, 0.35)

LEG_FIELDS: tuple[str, ...] = tuple(f.name for f in fields(LanderParams))
PLANAR_FIELDS: tuple[str, ...] = tuple(f.name for f in fields(PlanarLanderParams)
                                       if f.name != "leg")
_FIELD_ORDER = LEG_FIELDS + PLANAR_FIELDS

_SLOPES: dict[str, Any] = {
    "slope_deg": (-SLOPE_DESIGN_LIMIT_DEG, SLOPE_DESIGN_LIMIT_DEG),
    "touchdown_horizontal_velocity_m_s": (-0.5, 0.5),
    "touchdown_pitch_deg": (-10.0, 10.0),
    "touchdown_pitch_rate_deg_s": (-30.0, 30.0),
    "ground_friction": SKID_FRICTION,
}

#: Named domains of the planar lander: parameter -> value, (low, high) range or {"choices"}.
PLANAR_DOMAINS: dict[str, dict[str, Any]] = {
    # Table 2: the paper's landing, nothing drawn
    "nominal": {},
    # vertical and level on flat ground: the first environment's task (Table 5's ranges)
    "flat": dict(TABLE5_RANGES),
    "slopes": dict(_SLOPES),
    # the Moon: its gravity, and a dissipative regolith (the plastic soil, restitution 0.2-0.5)
    # under the same skid feet
    "lunar": {**_SLOPES, "gravity_m_s2": "moon", "soil_model": "plastic",
              "soil_restitution": (0.2, 0.5)},
    # a comet or an asteroid: gravity 1e-4 to 1e-2 m/s^2 (67P and Ryugu near 2e-4 and 1e-4,
    # Eros 6e-3), touchdown at 0.1-1 m/s (Philae's was 1 m/s), a slow horizontal drift, no
    # pitch rate (the fall from release lasts minutes: a rate would spin the lander many turns)
    "small-body": {
        "gravity_m_s2": (1e-4, 1e-2),
        "touchdown_velocity_m_s": (0.1, 1.0),
        "slope_deg": (-SLOPE_DESIGN_LIMIT_DEG, SLOPE_DESIGN_LIMIT_DEG),
        # (slow enough that the lander always approaches a slope: the normal speed at
        # touchdown stays positive, 0.1 cos 10 - 0.1 sin 10 > 0)
        "touchdown_horizontal_velocity_m_s": (-0.1, 0.1),
        "touchdown_pitch_deg": (-10.0, 10.0),
        "soil_model": "plastic",
        "soil_restitution": (0.3, 0.9),
        "ground_friction": SKID_FRICTION,
    },
}


def _planar_convert(name: str, value: Any, where: str) -> Any:
    if name == "soil_model":
        if not isinstance(value, str) or value not in SOIL_MODELS:
            raise ValueError(f"{where}[{name!r}] = {value!r} is not one of "
                             f"{', '.join(SOIL_MODELS)}")
        return value
    if name == "soil_restitution" and value is None:
        return None
    return _convert(name, value, where)


class _PlanarEntry(_Entry):
    """A domain entry whose values are converted with the planar lander's names."""

    def __init__(self, name: str, spec: Any, where: str):
        if name in ("soil_model",) and isinstance(spec, str):
            spec = _planar_convert(name, spec, where)
            super().__init__("spring_model", spec, where)  # a string entry, kept as it is
            self.name = name
            return
        if isinstance(spec, Mapping) and set(spec) == {"choices"} and name == "soil_model":
            for v in spec["choices"] if isinstance(spec["choices"], (list, tuple)) else ():
                _planar_convert(name, v, where)
            super().__init__("spring_model", spec, where)
            self.name = name
            return
        super().__init__(name, spec, where)


def _parse(spec: Mapping[str, Any], where: str) -> dict[str, _Entry]:
    if not isinstance(spec, Mapping):
        raise ValueError(f"{where} must be a mapping of PlanarLanderParams / LanderParams "
                         f"fields; got {spec!r}")
    unknown = [k for k in spec if k not in _FIELD_ORDER]
    if unknown:
        raise ValueError(
            f"{where} has unknown parameter(s) {', '.join(map(repr, unknown))}; valid names are "
            f"the fields of LanderParams and PlanarLanderParams: {', '.join(_FIELD_ORDER)}")
    if "drop_height_m" in spec and "touchdown_velocity_m_s" in spec and \
            spec["touchdown_velocity_m_s"] is not None:
        raise ValueError(
            f"{where} sets both drop_height_m and touchdown_velocity_m_s; give one of them")
    return {name: _PlanarEntry(name, spec[name], where) for name in _FIELD_ORDER if name in spec}


def _require_drop(p: PlanarLanderParams, where: str) -> None:
    """ValueError unless the lander falls: the reward is normalised by the landing's best
    possible deceleration v_n^2 / (2 Y), zero for a set-down at rest."""
    if not p.leg.touchdown_speed_m_s > 0.0:
        name = ("touchdown_velocity_m_s" if p.leg.touchdown_velocity_m_s is not None
                else "drop_height_m")
        raise ValueError(
            f"{where}: {name} = {getattr(p.leg, name)!r} gives no drop (touchdown speed 0); the "
            "environment's reward is normalised by the landing's best possible deceleration "
            f"v^2/(2 Y), which needs one: valid range of {name} (0, ...]")


class PlanarDomain(_DomainBase):
    """A validated domain over a base :class:`PlanarLanderParams` (see the module docstring).

    The interface of :class:`vrd_gym.envs.Domain`: ``entries``, ``corners()``,
    ``fixed_params``, ``random_parameters``, ``sample(rng, options)``. Every value and both ends
    of every range are checked when the domain is built (a ValueError names the argument), and
    so is the touchdown of every corner (``vrd_gym.physics.planar_model.touchdown``: a fall that
    reaches the ground from above).
    """

    _named = PLANAR_DOMAINS
    _params_class = PlanarLanderParams
    _field_order = _FIELD_ORDER
    _spec_help = ("a mapping of LanderParams / PlanarLanderParams fields to values, (low, high) "
                  "ranges or {'choices': [...]}")
    _params_help = "a PlanarLanderParams or None"
    _parse = staticmethod(_parse)
    _require_drop = staticmethod(_require_drop)

    def __init__(self, spec: DomainSpec = "nominal", base: PlanarLanderParams | None = None,
                 overrides: Mapping[str, Any] | None = None, where: str = "domain"):
        super().__init__(spec, base, overrides, where)

    def corners(self) -> list[tuple[str, PlanarLanderParams]]:
        """``("", fixed parameters)`` and, for each drawn parameter, its extremes on them."""
        return list(self._corners)

    @staticmethod
    def _make(base: PlanarLanderParams, changes: dict[str, Any],
              where: str) -> PlanarLanderParams:
        leg = {k: v for k, v in changes.items() if k in LEG_FIELDS}
        planar = {k: v for k, v in changes.items() if k not in LEG_FIELDS}
        if "drop_height_m" in leg and "touchdown_velocity_m_s" not in leg:
            leg["touchdown_velocity_m_s"] = None
        if planar.get("soil_model") == "paper" and "soil_restitution" not in planar:
            planar["soil_restitution"] = None
        try:
            p = base
            if leg:
                p = p.with_leg(**leg)
            if planar:
                p = p.replace(**planar)
        except ValueError as exc:
            raise ValueError(f"{where}: {exc}") from None
        _require_drop(p, where)
        return p

    @property
    def fixed_params(self) -> PlanarLanderParams:
        return self._fixed_base

    def sample(self, rng: np.random.Generator,
               options: Mapping[str, Any] | None = None) -> PlanarLanderParams:
        """One episode's parameters; ``options`` (reset options) may hold ``"params"`` (a
        complete PlanarLanderParams) and any field with a value, range or choices. The domain's
        own draws are always made, so the generator advances alike with or without options."""
        p: PlanarLanderParams = self._sample(rng, options)
        return p
