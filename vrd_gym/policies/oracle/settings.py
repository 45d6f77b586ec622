"""The oracle's settings and the part of an environment configuration it depends on."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from ...envs import EnvConfig

__all__ = [
    "DEFAULT_ORACLE_EPISODES",
    "MODES",
    "ORACLE_ENV_KEYS",
    "OracleSettings",
    "oracle_env",
]

#: Episodes of a randomised scenario the oracle plans by default (its first ones, seeds
#: ``seed, seed + 1, ...``): each landing is one optimisation, typically 0.4-4 s on one core.
DEFAULT_ORACLE_EPISODES = 20

#: The environment arguments that change the return of a given action sequence on given
#: parameters (the others, the domain, the observations and the sensor noise, do not: the
#: parameters are given exactly and the schedule is open loop).
ORACLE_ENV_KEYS: tuple[str, ...] = (
    "action_mode", "c_min", "c_max", "ctrl_dt", "sim_dt", "w_peak", "w_rebound", "w_bottom",
    "w_crash", "settle_time", "settle_energy_fraction", "settle_clearance", "max_episode_steps",
)

#: How a schedule's damping offsets act (see :class:`~vrd_gym.policies.oracle.Schedule`).
MODES = ("scale", "shift")


@dataclass(frozen=True)
class OracleSettings:
    """The optimiser's settings (part of the cache key).

    Attributes:
        n_knots: knots of the damping offset over the deceleration phase.
        knot_power: knot ``j`` of ``n`` sits at ``T (j / (n - 1)) ** knot_power`` (> 1: denser
            early, at the leg's impact).
        horizon: ``T`` = ``horizon`` x the base landing's deceleration time (touchdown to the
            inversion point; the best constant deceleration's stop time ``2 Y / v`` if it has
            none).
        c_ref_fraction: ``c_ref`` of the multiplicative offset, as a fraction of the commanded
            range ``c_max - c_min`` (added to the passive damping).
        popsize: candidates per CMA-ES instance and generation.
        starts: ``(mode, sigma)`` of the CMA-ES instances started from each start base: the
            offsets' mode (see :class:`~vrd_gym.policies.oracle.Schedule`) and the initial
            step size.
        n_start_bases: how many of the best bases start instances.
        prune_after: after this many generations only the ``keep`` instances with the best
            returns go on (the others are in worse basins: bottoming out, say).
        keep: see ``prune_after``.
        max_generations: at most this many generations.
        patience: stop when the best return has not improved by more than ``tol`` for this many
            generations.
        tol: see ``patience`` (in return units).
        plans: stroke fractions of the constant-force plans added to the bases, each with the
            damper opened and held closed after the planned inversion (empty: the heuristics
            only); 0.5, 0.55, ..., 1 by default (a plan is one more lander in one batch).
        seed: the optimiser's seed.
    """

    n_knots: int = 12
    knot_power: float = 1.5
    horizon: float = 1.25
    c_ref_fraction: float = 0.02
    popsize: int = 12
    starts: tuple[tuple[str, float], ...] = (("scale", 0.2), ("scale", 0.5), ("shift", 0.3))
    n_start_bases: int = 2
    prune_after: int = 20
    keep: int = 2
    max_generations: int = 80
    patience: int = 20
    tol: float = 1e-4
    plans: tuple[float, ...] = tuple(round(0.5 + 0.05 * i, 2) for i in range(11))
    seed: int = 0

    def __post_init__(self) -> None:
        if self.n_knots < 2:
            raise ValueError(f"n_knots = {self.n_knots!r} must be at least 2")
        for name in ("knot_power", "horizon", "c_ref_fraction"):
            if not getattr(self, name) > 0.0:
                raise ValueError(f"{name} = {getattr(self, name)!r} must be positive")
        if self.popsize < 2 or self.max_generations < 1 or self.patience < 1:
            raise ValueError("popsize must be at least 2, max_generations and patience at least 1")
        starts = tuple((str(m), float(sg)) for m, sg in self.starts)
        if not starts or any(m not in MODES or not sg > 0.0 for m, sg in starts):
            raise ValueError(f"starts = {self.starts!r} must be (mode, sigma) pairs with a mode "
                             f"of {', '.join(MODES)} and a positive sigma")
        object.__setattr__(self, "starts", starts)
        if self.n_start_bases < 1 or self.keep < 1 or self.prune_after < 0:
            raise ValueError("n_start_bases and keep must be at least 1, prune_after at least 0")
        if any(not 0.0 < f <= 1.0 for f in self.plans):
            raise ValueError(f"plans = {self.plans!r}: stroke fractions must be in (0, 1]")
        object.__setattr__(self, "plans", tuple(float(f) for f in self.plans))


def oracle_env(config: EnvConfig | None = None) -> dict[str, Any]:
    """The return-relevant settings of ``config`` (:data:`ORACLE_ENV_KEYS`, the environment's
    defaults for None) as a plain mapping, so that equal configurations hash equally; a
    configuration the oracle cannot plan for raises ValueError."""
    cfg = config if config is not None else EnvConfig()
    if not isinstance(cfg, EnvConfig):
        raise ValueError(f"config must be an EnvConfig or None; got {config!r}")
    if cfg.action_mode != "damping+ratchet":
        raise ValueError("the oracle commands the damper and the ratchet: action_mode must be "
                         f"'damping+ratchet'; got {cfg.action_mode!r}")
    if cfg.max_episode_steps is None:
        raise ValueError("the oracle needs a finite max_episode_steps (its schedule's length)")
    return {
        "action_mode": cfg.action_mode, "c_min": cfg.c_min, "c_max": cfg.c_max,
        "ctrl_dt": cfg.ctrl_dt, "sim_dt": cfg.sim_dt, **cfg.weights,
        "settle_time": cfg.settle_time, "settle_energy_fraction": cfg.settle_energy_fraction,
        "settle_clearance": cfg.settle_clearance, "max_episode_steps": cfg.max_episode_steps,
    }
