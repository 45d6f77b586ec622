"""The benchmark's scenario suites: fixed, seeded landings, keyed by environment.

A :class:`Suite` belongs to one environment (its Gymnasium id; the runner builds that
environment's native vector environment) and holds named :class:`ScenarioGroup` s, each of
:class:`Scenario` s: an environment configuration (an :class:`~vrd_gym.envs.EnvConfig`) and the
seed of its first episode. The suite is fixed, seeds included, so every run of it gives the same
numbers.

The lander's suite (``SUITES["vrd"]``, :data:`SUITE` its groups):

* ``nominal``: the Table 2 reference design dropped from Table 2's 0.5 m (one landing);
* ``table5``: the Table 5 ranges of chassis mass, gravity, ground stiffness and ground friction,
  drawn uniformly, at the 0.5 m drop; episode ``i`` is seeded ``1000 + i``;
* ``gravity``: the nominal drop under each gravity preset of :data:`vrd_gym.GRAVITY_PRESETS`;
* ``drop-height``: the nominal design dropped from 0.1 to 1 m; the passive VRD bottoms out from
  0.4 m on.

A randomised case (the domain draws parameters, or the sensors are noisy) runs ``--episodes``
landings; a deterministic case runs once, since every episode of it is the same landing.

The planar lander's suite (``SUITES["planar"]``, ``vrd-gym evaluate --env planar``): one
randomised case per domain of ``vrd_gym/VRDPlanarLander-v0`` (its default settings: actuator
lag, pawl delay and sensor noise on), ``flat`` (seeds from 100000), ``slopes`` (200000, the
headline group), ``lunar`` (300000) and ``small-body`` (400000); the controllers' gains were
tuned on other seeds (``experiments/tune_planar_heuristics.py``, from 910000). The headroom a
learner has, the best heuristic against the oracle on the same landings, is reported on
``slopes`` and ``lunar`` (:attr:`Suite.headroom_groups`).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any

import numpy as np

from .. import ENV_ID, PLANAR_ENV_ID
from ..envs import AnyEnvConfig, EnvConfig
from ..envs.planar import PlanarEnvConfig
from ..params import GRAVITY_PRESETS
from ..policies.passive import passive_name, planar_passive_name
from .stats import episode_records, planar_episode_records

__all__ = [
    "DEFAULT_EPISODES",
    "DROP_HEIGHTS_M",
    "SUITE",
    "SUITES",
    "Scenario",
    "ScenarioGroup",
    "Suite",
    "resolve_suite",
]

#: Default episode count of a randomised group.
DEFAULT_EPISODES = 200

#: The drop heights of the ``drop-height`` group [m].
DROP_HEIGHTS_M: tuple[float, ...] = (0.1, 0.2, 0.3, 0.4, 0.5, 0.75, 1.0)


@dataclass(frozen=True)
class Scenario:
    """One case of a scenario group: an environment configuration and the seed of its first
    episode (episode ``i`` is seeded ``seed + i``)."""

    name: str
    config: AnyEnvConfig
    seed: int

    @property
    def randomised(self) -> bool:
        """True if its episodes differ (a domain draws parameters, or sensors are noisy)."""
        cfg = self.config
        return bool(cfg.domain.random_parameters) or cfg.sensor_noise is not None

    @property
    def env_kwargs(self) -> dict[str, Any]:
        """The configuration's settings that differ from the defaults (for reports)."""
        return self.config.kwargs


@dataclass(frozen=True)
class ScenarioGroup:
    """A named group of scenarios, reported together (one table)."""

    name: str
    title: str
    scenarios: tuple[Scenario, ...]


def _lander_leg(params: Any) -> str:
    """The leg of a lander's episode: its spring model, ``-undamped`` without Table 2's
    hinge damping (the passive design of the leg has this name after ``passive-``)."""
    return passive_name(params.spring_model, params.damped)[len("passive-"):]


def _lander_oracle(leg: str) -> str:
    # the registered oracles: "oracle" of the damped VRD leg, "oracle-SPRING" of another
    return "oracle" if leg == "vrd" else f"oracle-{leg}"


@dataclass(frozen=True)
class Suite:
    """The scenario groups of one environment, and how its results are normalised.

    Attributes:
        name: the key of :data:`SUITES` (``vrd-gym evaluate --env NAME``).
        env_id: the environment's Gymnasium id (its ``vector_entry_point`` runs the episodes).
        groups: the groups by name, in report order.
        headline_group: the group of the headline comparison (a randomised one).
        leg_of: the leg of an episode's parameters (the design whose passive version scores 0
            and whose oracle scores 1 in the normalised score).
        passive_of, oracle_of: the registered names of a leg's passive design and oracle.
        reference_oracle: the oracle of the ``return_gap_to_oracle`` column.
        records: the per-episode quantities of a case's last-step infos and configuration
            (:func:`~vrd_gym.benchmark.stats.episode_records` for the lander: another
            environment brings its own, with the same keys the summary reads).
        headroom_groups: the groups whose report states the headroom: the best heuristic's
            mean return against the reference oracle's, with its paired interval.
    """

    name: str
    env_id: str
    groups: Mapping[str, ScenarioGroup]
    headline_group: str
    leg_of: Callable[[Any], str]
    passive_of: Callable[[str], str]
    oracle_of: Callable[[str], str]
    reference_oracle: str = "oracle"
    records: Callable[[Sequence[Mapping[str, Any]], Any], dict[str, np.ndarray]] = \
        episode_records
    description: str = field(default="")
    headroom_groups: tuple[str, ...] = ()

    def resolve(self, spec: str | Sequence[str]) -> list[ScenarioGroup]:
        """Scenario groups from names (a list or a comma-separated string) or ``all``."""
        if not isinstance(spec, (str, Sequence)) or any(
                not isinstance(s, str) for s in ([spec] if isinstance(spec, str) else spec)):
            raise ValueError(f"scenario groups must be names; got {spec!r}")
        names = [s.strip() for s in (spec.split(",") if isinstance(spec, str) else spec)]
        names = [n for n in names if n]
        if not names:
            raise ValueError(f"no scenario group given ({spec!r}); valid: all, "
                             f"{', '.join(self.groups)}")
        if "all" in names:
            return list(self.groups.values())
        bad = [n for n in names if n not in self.groups]
        if bad:
            raise ValueError(f"unknown scenario group {bad[0]!r}; valid: all, "
                             f"{', '.join(self.groups)}")
        return [self.groups[n] for n in dict.fromkeys(names)]


def _lander_suite() -> Suite:
    def sc(name: str, seed: int, **kwargs: Any) -> Scenario:
        return Scenario(name, EnvConfig(**kwargs), seed)

    groups = [
        ScenarioGroup("nominal", "Nominal drop (Table 2, H = 0.5 m)", (sc("nominal", 0),)),
        ScenarioGroup("table5", "Table 5 randomised domain (H = 0.5 m)",
                      (sc("table5", 1000, domain="table5"),)),
        ScenarioGroup("gravity", "Gravity presets (nominal drop)", tuple(
            sc(body, 2000, domain={"gravity_m_s2": body}) for body in GRAVITY_PRESETS)),
        ScenarioGroup("drop-height", "Drop heights (nominal design)", tuple(
            sc(f"H={h:g}m", 3000, drop_height=h) for h in DROP_HEIGHTS_M)),
    ]
    return Suite("vrd", ENV_ID, MappingProxyType({g.name: g for g in groups}),
                 headline_group="table5", leg_of=_lander_leg,
                 passive_of=lambda leg: f"passive-{leg}", oracle_of=_lander_oracle,
                 description="the VRD lander's landings")


def _planar_leg(params: Any) -> str:
    """The leg of a planar episode (its legs' spring model, ``-undamped`` without damping)."""
    return _lander_leg(params.leg)


def _planar_oracle(leg: str) -> str:
    return "planar-oracle" if leg == "vrd" else f"planar-oracle-{leg}"


#: The planar suite's groups: (name, title, first seed).
PLANAR_GROUPS: tuple[tuple[str, str, int], ...] = (
    ("flat", "Flat: vertical and level, Table 5's ranges", 100_000),
    ("slopes", "Slopes to 10 deg both ways, horizontal velocity, pitch and pitch rate", 200_000),
    ("lunar", "Lunar: slopes, Moon gravity, plastic regolith", 300_000),
    ("small-body", "Small body: comet or asteroid gravity, 0.1-1 m/s touchdown", 400_000),
)


def _planar_suite() -> Suite:
    groups = [ScenarioGroup(name, title, (Scenario(name, PlanarEnvConfig(domain=name), seed),))
              for name, title, seed in PLANAR_GROUPS]
    return Suite("planar", PLANAR_ENV_ID, MappingProxyType({g.name: g for g in groups}),
                 headline_group="slopes", leg_of=_planar_leg,
                 passive_of=lambda leg: planar_passive_name(*_split_leg(leg)),
                 oracle_of=_planar_oracle, reference_oracle="planar-oracle",
                 records=planar_episode_records,
                 description="the planar three-legged lander's landings",
                 headroom_groups=("slopes", "lunar"))


def _split_leg(leg: str) -> tuple[str, bool]:
    return (leg[: -len("-undamped")], False) if leg.endswith("-undamped") else (leg, True)


#: The benchmark's suites by name, one per environment.
SUITES: Mapping[str, Suite] = MappingProxyType({"vrd": _lander_suite(),
                                                "planar": _planar_suite()})

#: The lander's scenario groups by name.
SUITE: Mapping[str, ScenarioGroup] = SUITES["vrd"].groups


def resolve_suite(spec: str | Sequence[str], env: str = "vrd") -> list[ScenarioGroup]:
    """Scenario groups of the suite ``env`` from names (a list or a comma-separated string)
    or ``all``."""
    if env not in SUITES:
        raise ValueError(f"unknown environment {env!r}; valid: {', '.join(SUITES)}")
    return SUITES[env].resolve(spec)
