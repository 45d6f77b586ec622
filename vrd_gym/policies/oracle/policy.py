"""The oracle as a policy: :class:`OraclePolicy` replays each episode's optimised schedule."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from types import MappingProxyType
from typing import Any

import numpy as np

from ...envs import AnyEnvConfig, EnvConfig
from ...envs._config import DEFAULT_C_MAX, DEFAULT_C_MIN, DEFAULT_CTRL_DT
from ...params import SPRING_MODELS, LanderParams
from ..base import Policy
from .cache import OracleResult
from .optimiser import oracle_schedules
from .schedule import ScheduleReplay
from .settings import DEFAULT_ORACLE_EPISODES, OracleSettings, oracle_env

__all__ = ["OraclePolicy"]


class OraclePolicy(ScheduleReplay, Policy):
    """The oracle as a :class:`~vrd_gym.policies.Policy`: replays each episode's optimised
    open-loop schedule.

    It plans with the episodes' parameters (``needs_episode_parameters``): a rollout calls
    ``plan(params, config)`` after ``reset(n)``, which looks up or computes the schedule of
    each landing (a progress bar over the landings to optimise) and restarts the replay.

    Args:
        settings: the optimiser's settings.
        cache: True (the default folder), a folder, or False.
        progress: show a progress bar while optimising.
        max_episodes: the episodes of a randomised scenario the oracle runs (the benchmark runs
            the first ``min(episodes, max_episodes)``); None: all.
        c_min, c_max, ctrl_dt: the commanded damping range [N m s/rad] and control interval [s]
            (the heuristics' defaults, so that the oracle has the same actuators).
        spring: the leg's spring model (the VRD by default); the policy is called ``oracle``
            for the VRD and ``oracle-SPRING`` for another (its bases are the heuristics written
            for that spring).
    """

    name = "oracle"
    kind = "oracle"
    description = ("trajectory optimisation (CMA-ES) of an open-loop damping and ratchet "
                   "schedule, knowing every parameter of the episode")
    needs_episode_parameters = True

    def __init__(self, settings: OracleSettings | None = None, *,
                 cache: bool | str | Path = True, progress: bool = True,
                 max_episodes: int | None = DEFAULT_ORACLE_EPISODES,
                 c_min: float = DEFAULT_C_MIN, c_max: float = DEFAULT_C_MAX,
                 ctrl_dt: float = DEFAULT_CTRL_DT, spring: str = "vrd"):
        if spring not in SPRING_MODELS:
            raise ValueError(f"spring = {spring!r} is not one of {', '.join(SPRING_MODELS)}")
        if max_episodes is not None and max_episodes < 1:
            raise ValueError(f"max_episodes = {max_episodes!r} must be at least 1 or None")
        self.settings = settings or OracleSettings()
        self.cache = cache
        self.progress = progress
        self.max_episodes = max_episodes
        self.spring = spring
        if spring != "vrd":
            self.name = f"oracle-{spring}"
            self.description = self.description + f" ({spring} spring)"
        self._env: dict[str, Any] = {
            "spring": spring, "action_mode": "damping+ratchet", "c_min": float(c_min),
            "c_max": float(c_max), "ctrl_dt": float(ctrl_dt)}
        oracle_env(EnvConfig(**self._env))  # a bad range fails here, not at the first episode
        self.results: list[OracleResult] = []
        self._known: dict[str, OracleResult] = {}
        self._schedules: list[np.ndarray] = []
        self._k = 0

    @property
    def env_overrides(self) -> Mapping[str, Any]:
        return MappingProxyType(dict(self._env))

    def plan(self, params: Sequence[LanderParams], config: AnyEnvConfig) -> None:
        """The coming episodes' parameters (one per row of the observation batches) and the
        configuration they run in (the policy's own overrides applied)."""
        if not isinstance(config, EnvConfig):
            raise ValueError(f"{self.name} lands the first lander: config = {config!r} must be "
                             "an EnvConfig")
        config = self.env_config(config)
        self.results = oracle_schedules([(p, config) for p in params], self.settings,
                                        cache=self.cache, progress=self.progress,
                                        label=self.name, known=self._known)
        self._schedules = [r.actions for r in self.results]
        self._k = 0

    def remember(self, results: Sequence[OracleResult]) -> None:
        """Keep ``results`` in memory: :meth:`plan` takes a landing's schedule from them before
        the cache or an optimisation (the benchmark optimises the landings of a run on its
        backend first, then ships the policy with them to the tasks that replay them)."""
        self._known.update({r.key: r for r in results})
