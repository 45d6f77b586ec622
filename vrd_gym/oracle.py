"""The oracle: the best landing any controller with these actuators achieves, found by
trajectory optimisation.

The theoretical best of Eq 30 (a constant deceleration over the whole stroke) is a bound no real
leg reaches: the leg's own mass hitting the ground, the drum's preload and the ground's
compliance set a floor above it. The oracle gives the real bound of the environment's actuator
set (the semi-active hinge damper and the ratchet): it knows every parameter of the episode,
plans the whole landing open loop and maximises the environment's own return, so it is judged
by exactly the metric the agents are.

**The schedule.** One action per control step. It is built on a *base*: the realised actions of
the best heuristic controllers of :mod:`vrd_gym.heuristics` on this very landing, or of
constant-force plans computed from the episode's parameters (:func:`constant_force_plan`, for a
range of stroke fractions). A candidate changes its base by

* a damping offset ``delta(t)``, piecewise linear through ``n_knots`` knots over the base's
  deceleration phase (denser early, where the leg hits the ground; after the last knot the
  offset holds), either scaling the hinge damping in force (``mode="scale"``)::

      c(t) = (c_base(t) + c_ref) exp(delta(t)) - c_ref,   clipped to the commanded range

  (``c_ref`` a small fraction of the range: a uniform offset scales the damper's force
  uniformly over the stroke, where an offset of the command would act mostly where the damping
  is small) or added to the damping command (``mode="shift"``: reaches a damper near its open
  end, which scaling does slowly);
* a shift of the step from which the ratchet is engaged.

A zero offset gives back the base, and every base is a candidate, so the oracle is never worse
than the best heuristic on the same landing.

**The optimiser.** CMA-ES (the ``cma`` package): a few instances (each of the best bases with
a scaling offset of a small and of a large initial step and a shifting one) whose candidates of
one generation are simulated together, one call of the vector environment's compiled step per
control step for all of them, every candidate on the same parameters (:func:`simulate_schedules`,
bitwise the return of :class:`~vrd_gym.envs.vector.VRDLanderVectorEnv`). After ``prune_after``
generations only the best instances go on (the others sit in worse basins: bottoming out,
typically). Seeded; it stops when the best return has not improved by ``tol`` for ``patience``
generations, at ``max_generations``, or when every instance has stopped by its own criteria
(among them a generation in which no candidate changes the return at all: a foot held by
friction, whose leg no damper can move). The result reports the episodes simulated, the
generations and the best return after each of them.

**The policy.** :class:`OraclePolicy` replays the optimised schedule of each episode. It needs
the episodes' parameters before their first step: the evaluation calls
:meth:`OraclePolicy.set_episodes` (the episodes' :class:`~vrd_gym.params.LanderParams` and the
environment's arguments) after ``reset(n)``. Results are cached on disk, one JSON file per
landing, keyed by a hash of the parameters, the environment configuration, the optimiser's
settings and the code's version (the source of every module that determines the result), in
``$VRD_GYM_CACHE/oracle``, or ``.cache/oracle`` at the repository root.

::

    python -m vrd_gym.oracle --episodes 20       # the whole suite's oracle, with statistics
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import sys
import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from types import MappingProxyType
from typing import Any

import numpy as np

from .baselines import Policy
from .envs import _step as S
from .envs._config import DEFAULT_C_MAX, DEFAULT_C_MIN, DEFAULT_CTRL_DT, EnvConfig
from .jsonsafe import json_safe
from .params import SPRING_MODELS, LanderParams
from .simulation import LanderBatch, SimulationError

__all__ = [
    "DEFAULT_ORACLE_EPISODES",
    "ORACLE_ENV_KEYS",
    "BaseSchedule",
    "OraclePolicy",
    "OracleResult",
    "OracleSettings",
    "Schedule",
    "SimulatedBatch",
    "base_schedules",
    "cache_dir",
    "code_version",
    "constant_force_plan",
    "oracle_key",
    "oracle_schedule",
    "oracle_schedules",
    "oracle_suite",
    "return_gap",
    "simulate_schedules",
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

#: The modules whose source determines an oracle result (the code's version of the cache key).
_VERSION_MODULES: tuple[str, ...] = (
    "oracle.py", "heuristics.py", "baselines.py", "params.py", "simulation.py",
    "envs/_step.py", "envs/_config.py", "envs/vector.py", "envs/domain.py", "physics",
)


# ====================================================================== settings ==
#: How a schedule's damping offsets act (see :class:`Schedule`).
_MODES = ("scale", "shift")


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
            offsets' mode (see :class:`Schedule`) and the initial step size.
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
        if not starts or any(m not in _MODES or not sg > 0.0 for m, sg in starts):
            raise ValueError(f"starts = {self.starts!r} must be (mode, sigma) pairs with a mode "
                             f"of {', '.join(_MODES)} and a positive sigma")
        object.__setattr__(self, "starts", starts)
        if self.n_start_bases < 1 or self.keep < 1 or self.prune_after < 0:
            raise ValueError("n_start_bases and keep must be at least 1, prune_after at least 0")
        if any(not 0.0 < f <= 1.0 for f in self.plans):
            raise ValueError(f"plans = {self.plans!r}: stroke fractions must be in (0, 1]")
        object.__setattr__(self, "plans", tuple(float(f) for f in self.plans))


def _env_config(env_kwargs: Mapping[str, Any] | None) -> dict[str, Any]:
    """The return-relevant environment arguments (:data:`ORACLE_ENV_KEYS`), validated, with
    every default filled in (so that equal configurations hash equally)."""
    kw = {k: v for k, v in (env_kwargs or {}).items() if k in ORACLE_ENV_KEYS}
    kw.setdefault("action_mode", "damping+ratchet")
    if kw["action_mode"] != "damping+ratchet":
        raise ValueError("the oracle commands the damper and the ratchet: action_mode must be "
                         f"'damping+ratchet'; got {kw['action_mode']!r}")
    cfg = EnvConfig(**kw)
    if cfg.max_episode_steps is None:
        raise ValueError("the oracle needs a finite max_episode_steps (its schedule's length)")
    return {
        "action_mode": cfg.action_mode, "c_min": cfg.c_min, "c_max": cfg.c_max,
        "ctrl_dt": cfg.ctrl_dt, "sim_dt": cfg.sim_dt, **cfg.weights,
        "settle_time": cfg.settle_time, "settle_energy_fraction": cfg.settle_energy_fraction,
        "settle_clearance": cfg.settle_clearance, "max_episode_steps": cfg.max_episode_steps,
    }


# ================================================================ batched replay ==
@dataclass
class SimulatedBatch:
    """Episodes of open-loop schedules: returns, lengths [control steps], last-step infos."""

    returns: np.ndarray
    lengths: np.ndarray
    infos: list[dict[str, Any]]


class _Simulator:
    """The vector environment's own step for a population, without its autoreset.

    Each control step is one call of the compiled step of
    :class:`~vrd_gym.envs.vector.VRDLanderVectorEnv` (``_step.step_batch``) on the same
    per-lander state, rows and configuration the environment sets up (``LanderBatch``,
    ``EnvConfig.fill_row``), so a schedule's return is bitwise the environment's; landers whose
    episode has ended are skipped instead of being reset and run on (most of a population's
    episodes settle long before its slowest).
    """

    def __init__(self, params: LanderParams, env: Mapping[str, Any]):
        self.params = params
        self.cfg = EnvConfig(**env)
        self._batches: dict[int, tuple[LanderBatch, np.ndarray]] = {}

    def run(self, actions: np.ndarray) -> SimulatedBatch:
        n, length, _ = actions.shape
        cfg = self.cfg
        entry = self._batches.get(n)
        if entry is None:
            entry = self._batches[n] = (LanderBatch([self.params] * n, cfg.sim_dt),
                                        np.zeros((n, S.N_F)))
        batch, f = entry
        for i in range(n):
            batch.reset_one(i, self.params)
            cfg.fill_row(f[i], self.params)
        obs = np.empty((n, cfg.obs_dim), np.float32)
        rew = np.zeros(n)
        term = np.zeros(n, dtype=np.bool_)
        trunc = np.zeros(n, dtype=np.bool_)
        done = np.zeros(n, dtype=np.bool_)
        returns = np.full(n, np.nan)
        lengths = np.zeros(n, dtype=np.int64)
        infos: list[dict[str, Any]] = [{} for _ in range(n)]
        step = np.zeros((n, 2))
        k = 0
        while not done.all():
            step[:] = actions[:, min(k, length - 1)]
            S.step_batch(batch.state, batch.acc, batch.param_rows, batch.tables.array, f, step,
                         done, obs, rew, term, trunc, False)
            if f[:, S.F_STATUS].any():
                batch.check_finite()
                raise SimulationError("a lander's state stopped being finite")
            k += 1
            ended = (term | trunc) & ~done
            if ended.any():
                for i in np.flatnonzero(ended):
                    infos[i] = cfg.episode_info(batch, f, int(i))
                    returns[i] = infos[i]["episode_return"]
                    lengths[i] = k
                done |= ended
        return SimulatedBatch(returns, lengths, infos)


def _item(v: Any) -> Any:
    return v.item() if isinstance(v, np.generic) else v


def simulate_schedules(
    params: LanderParams, actions: np.ndarray, env_kwargs: Mapping[str, Any] | None = None
) -> SimulatedBatch:
    """Replay open-loop action sequences ``actions`` ``(n, steps, 2)`` on ``params``, all ``n``
    together (one call of the vector environment's compiled step per control step); an episode
    longer than its sequence repeats the last action. ``env_kwargs``: the environment's
    arguments (those of :data:`ORACLE_ENV_KEYS` count)."""
    a = np.ascontiguousarray(actions, dtype=np.float64)
    if a.ndim != 3 or a.shape[2] != 2 or a.shape[1] < 1:
        raise ValueError(f"actions must have shape (n, steps, 2); got {a.shape}")
    return _Simulator(params, _env_config(env_kwargs)).run(a)


# ===================================================================== the bases ==
@dataclass
class BaseSchedule:
    """A schedule the optimisation may start from: its realised actions and their outcome."""

    name: str
    actions: np.ndarray  # (steps, 2), one row per control step of the episode
    episode_return: float
    info: dict[str, Any]


def _matching_heuristic(name: str, env: Mapping[str, Any]) -> Policy:
    from .heuristics import get_heuristic  # noqa: PLC0415

    h = get_heuristic(name)
    # The benchmark's heuristics are built for the default command range; a different range
    # (a test's larger c_max) is given to the controller so that its commands mean the same.
    if (h.c_min, h.c_max, h.ctrl_dt) != (env["c_min"], env["c_max"], env["ctrl_dt"]):
        h.c_min, h.c_max, h.ctrl_dt = env["c_min"], env["c_max"], env["ctrl_dt"]
    return h


def _run_policy(policy: Policy, params: LanderParams, env: Mapping[str, Any]) -> BaseSchedule:
    """One closed-loop episode of ``policy`` on ``params``; its actions as they were given."""
    from .envs.vector import VRDLanderVectorEnv  # noqa: PLC0415

    vec = VRDLanderVectorEnv(1, parallel=False, **env)
    obs, _ = vec.reset(seed=0, options={"params": params})
    policy.reset(1)
    rows: list[np.ndarray] = []
    while True:
        a = np.asarray(policy.act(obs), dtype=np.float64).reshape(1, 2)
        # what the environment makes of the action: the damping command clipped, the ratchet
        # engaged or not (an identical replay, and a clean schedule to start from)
        a = np.array([[min(max(a[0, 0], -1.0), 1.0), 1.0 if a[0, 1] > 0.0 else -1.0]])
        rows.append(a[0])
        obs, _, term, trunc, info = vec.step(a)
        if term[0] or trunc[0]:
            infos = {k: _item(v[0]) for k, v in info.items() if k[0] != "_"}
            return BaseSchedule(policy.name, np.array(rows), float(infos["episode_return"]),
                                infos)


def constant_force_plan(params: LanderParams, env_kwargs: Mapping[str, Any] | None = None,
                        stroke_fraction: float = 1.0, hold: bool = False) -> np.ndarray:
    """The open-loop schedule of a constant total foot force, from the parameters, ``(steps, 2)``.

    For a nearly massless leg on a rigid ground, stopping the chassis (``m/3``, arriving at
    ``v_0``) over ``f Y`` (a fraction ``f`` of the available stroke) at the constant
    deceleration ``a = v_0^2 / (2 f Y)`` takes the foot force ``F* = (m/3)(g + a)``; the drum
    gives ``F_c`` (``design_foot_force_N``), the damper the rest: a hinge torque
    ``(F* - F_c) s cos(theta)`` at the leg rate ``v / (s cos(theta))``, so the total damping
    ``c(t) = (F* - F_c) (s cos(theta))^2 / v(t)`` [N m s/rad] along the planned motion
    ``v(t) = v_0 - a t`` (evaluated mid-step), clipped to the commanded range; the ratchet is
    engaged from the planned inversion point ``v_0 / a`` on, when the damper opens
    (``hold=False``) or closes (``hold=True``: ``c_max``, which stops a chassis that the
    saturated damper has not stopped yet; the ratchet holds the leg anyway once it has). Only
    the VRD springs hold the constant ``F_c``; for the other spring models the plan still uses
    it (a rough start).
    """
    env = _env_config(env_kwargs)
    p = params
    dt, c_min, c_max = env["ctrl_dt"], env["c_min"], env["c_max"]
    steps = int(env["max_episode_steps"])
    v0 = p.touchdown_speed_m_s
    y_avail = stroke_fraction * p.available_stroke_m
    s = p.leg_length_m
    y_td = -s * math.sin(p.rest_angle_rad)  # hinge height at touchdown [m]
    out = np.empty((steps, 2))
    out[:, 0] = -1.0
    out[:, 1] = -1.0
    if v0 <= 0.0:
        return out
    a = v0 * v0 / (2.0 * y_avail)
    force = p.chassis_mass_per_leg_kg * (p.gravity_m_s2 + a)
    extra = max(force - p.design_foot_force_N, 0.0)
    t_inv = v0 / a
    k_inv = min(int(math.ceil(t_inv / dt - 1e-9)), steps)
    t = (np.arange(k_inv) + 0.5) * dt
    v = np.maximum(v0 - a * t, 1e-3 * v0)
    travelled = v0 * t - 0.5 * a * t * t
    sin_th = np.clip(-(y_td - travelled) / s, -1.0, 1.0)
    lever2 = s * s * (1.0 - sin_th * sin_th)  # (s cos theta)^2
    c_cmd = np.clip(extra * lever2 / v - p.effective_hinge_damping, c_min, c_max)
    out[:k_inv, 0] = 2.0 * (c_cmd - c_min) / (c_max - c_min) - 1.0
    out[k_inv:, 1] = 1.0
    if hold:
        out[k_inv:, 0] = 1.0
    return out


def base_schedules(params: LanderParams, env_kwargs: Mapping[str, Any] | None = None,
                   plans: Sequence[float] = OracleSettings.plans) -> list[BaseSchedule]:
    """Every heuristic controller's realised schedule on ``params``, and the constant-force
    plans for the stroke fractions ``plans``, each with its outcome; best return first."""
    from .heuristics import heuristic_names  # noqa: PLC0415

    env = _env_config(env_kwargs)
    out = []
    for name in heuristic_names():
        h = _matching_heuristic(name, env)
        # a controller written for another spring model is not one of this leg's
        if h.env_kwargs.get("spring", params.spring_model) == params.spring_model:
            out.append(_run_policy(h, params, env))
    if plans:
        variants = [(f, hold) for hold in (False, True) for f in plans]
        acts = np.stack([constant_force_plan(params, env, f, hold) for f, hold in variants])
        sim = simulate_schedules(params, acts, env)
        for (f, hold), a, n, info in zip(variants, acts, sim.lengths, sim.infos):
            name = f"constant-force-plan-{f:g}" + ("-hold" if hold else "")
            out.append(BaseSchedule(name, a[: max(int(n), 1)].copy(),
                                    float(info["episode_return"]), info))
    out.sort(key=lambda b: -b.episode_return)
    return out


# =================================================================== the schedule ==
class Schedule:
    """The parametrised schedule around a base (see the module docstring).

    ``x`` has ``n_knots + 1`` components: the damping offsets at the knots and the ratchet's
    shift in mean knot spacings. ``mode="scale"``: an offset is the natural log of the factor
    on ``c + c_ref`` (the damper's force scaled); ``mode="shift"``: it is added to the damping
    command in action units (reaches an open damper's neighbourhood, which scaling does slowly).
    """

    def __init__(self, base: BaseSchedule, params: LanderParams, env: Mapping[str, Any],
                 settings: OracleSettings, mode: str = "scale"):
        if mode not in _MODES:
            raise ValueError(f"mode = {mode!r} is not one of {', '.join(_MODES)}")
        self.mode = mode
        steps = int(env["max_episode_steps"])
        a = base.actions
        if len(a) < steps:  # the episode ended early: its last action holds
            a = np.vstack([a, np.repeat(a[-1:], steps - len(a), axis=0)])
        self.base = a[:steps].copy()
        self.name = base.name
        self.steps = steps
        self.dt = float(env["ctrl_dt"])
        self.c_min, self.c_max = float(env["c_min"]), float(env["c_max"])
        span = self.c_max - self.c_min
        self.c_cmd_base = self.c_min + 0.5 * (self.base[:, 0] + 1.0) * span
        self.c_ref = params.effective_hinge_damping + settings.c_ref_fraction * span
        t_dec = base.info.get("deceleration_time", math.nan)
        t_stop = 2.0 * params.available_stroke_m / max(params.touchdown_speed_m_s, 1e-9)
        t_dec = t_stop if not (isinstance(t_dec, float) and math.isfinite(t_dec)) else t_dec
        self.horizon_s = min(settings.horizon * t_dec, steps * self.dt)
        n = settings.n_knots
        self.knots_s = self.horizon_s * np.linspace(0.0, 1.0, n) ** settings.knot_power
        self.weights = _hat_weights(np.arange(steps) * self.dt, self.knots_s)
        on = np.flatnonzero(self.base[:, 1] > 0.0)
        if on.size:
            self.ratchet_base = int(on[0])
        else:  # never engaged: shifts count from the inversion point
            self.ratchet_base = min(int(round(t_dec / self.dt)), steps)
        self.ratchet_unit = self.horizon_s / (n - 1) / self.dt  # steps per unit of the shift
        self.dim = n + 1

    def actions(self, x: np.ndarray) -> np.ndarray:
        """The action sequences ``(m, steps, 2)`` of the parameter vectors ``x`` ``(m, dim)``."""
        x = np.atleast_2d(np.asarray(x, dtype=np.float64))
        offset = x[:, :-1] @ self.weights.T  # (m, steps)
        out = np.empty((x.shape[0], self.steps, 2))
        if self.mode == "shift":
            out[:, :, 0] = np.clip(self.base[:, 0] + offset, -1.0, 1.0)
        else:
            c_tot = (self.c_cmd_base + self.c_ref) * np.exp(offset) - self.c_ref
            c_cmd = np.clip(c_tot, self.c_min, self.c_max)
            out[:, :, 0] = 2.0 * (c_cmd - self.c_min) / (self.c_max - self.c_min) - 1.0
        k_on = np.clip(np.rint(self.ratchet_base + x[:, -1] * self.ratchet_unit), 0, self.steps)
        out[:, :, 1] = np.where(np.arange(self.steps)[None, :] >= k_on[:, None], 1.0, -1.0)
        return out


def _hat_weights(t: np.ndarray, knots: np.ndarray) -> np.ndarray:
    """Piecewise-linear interpolation weights ``(len(t), len(knots))``, constant past the ends."""
    w = np.zeros((t.size, knots.size))
    j = np.clip(np.searchsorted(knots, t, side="right") - 1, 0, knots.size - 2)
    lo, hi = knots[j], knots[j + 1]
    frac = np.clip((t - lo) / (hi - lo), 0.0, 1.0)
    rows = np.arange(t.size)
    w[rows, j] = 1.0 - frac
    w[rows, j + 1] += frac
    return w


# ==================================================================== the result ==
@dataclass
class OracleResult:
    """The optimised schedule of one landing and how it was found."""

    key: str
    params: dict[str, Any]
    env: dict[str, Any]
    settings: dict[str, Any]
    actions: np.ndarray  # (steps of the episode, 2): the schedule replayed
    episode_return: float
    info: dict[str, Any]  # the last step's info of the optimised landing
    base: str  # the base the best schedule was built on
    base_returns: dict[str, float]  # every base's return (the heuristics' and the plans')
    evaluations: int  # episodes simulated (bases included)
    generations: int
    history: list[float]  # best return after the bases (entry 0) and after each generation
    wall_time_s: float
    from_cache: bool = False

    @property
    def best_heuristic(self) -> tuple[str, float]:
        """The best heuristic controller on this landing and its return."""
        from .heuristics import heuristic_names  # noqa: PLC0415

        names = [n for n in self.base_returns if n in set(heuristic_names())]
        if not names:
            return "", math.nan
        name = max(names, key=self.base_returns.__getitem__)
        return name, self.base_returns[name]

    def converged_generation(self, tol: float = 1e-3) -> int:
        """The first generation after which the best return was within ``tol`` of the final."""
        h = self.history
        return next(i for i, r in enumerate(h) if r >= h[-1] - tol)

    def to_json(self) -> dict[str, Any]:
        d = asdict(self)
        d["actions"] = self.actions.tolist()
        d.pop("from_cache")
        return json_safe(d)

    @classmethod
    def from_json(cls, d: Mapping[str, Any]) -> OracleResult:
        d = dict(d)
        d["actions"] = np.asarray(d["actions"], dtype=np.float64).reshape(-1, 2)
        d["info"] = {k: (math.nan if v is None else v) for k, v in d["info"].items()}
        return cls(**d, from_cache=True)


# ======================================================================= the cache ==
def cache_dir() -> Path:
    """``$VRD_GYM_CACHE/oracle``, else ``.cache/oracle`` at the repository root (the folder
    holding ``pyproject.toml`` above the package), else in the working directory."""
    env = os.environ.get("VRD_GYM_CACHE")
    if env:
        return Path(env) / "oracle"
    root = Path(__file__).resolve().parent.parent
    if (root / "pyproject.toml").is_file():
        return root / ".cache" / "oracle"
    return Path.cwd() / ".cache" / "oracle"


_CODE_VERSION: str | None = None


def code_version() -> str:
    """A hash of the source of every module that determines an oracle result (the physics,
    the environment's step, the heuristics, this module) and of the versions of the optimiser,
    numpy and numba."""
    global _CODE_VERSION
    if _CODE_VERSION is None:
        pkg = Path(__file__).resolve().parent
        h = hashlib.sha256()
        for rel in _VERSION_MODULES:
            path = pkg / rel
            files = sorted(path.glob("*.py")) if path.is_dir() else [path]
            for f in files:
                h.update(f.relative_to(pkg).as_posix().encode())
                h.update(f.read_bytes())
        import cma  # noqa: PLC0415
        import numba  # noqa: PLC0415

        h.update(f"cma {cma.__version__} numpy {np.__version__} numba {numba.__version__}"
                 .encode())
        _CODE_VERSION = h.hexdigest()[:16]
    return _CODE_VERSION


def oracle_key(params: LanderParams, env_kwargs: Mapping[str, Any] | None = None,
               settings: OracleSettings | None = None) -> str:
    """The cache key of one landing: a hash of its parameters, the environment configuration,
    the settings and :func:`code_version`."""
    blob = json.dumps({"params": params.to_dict(), "env": _env_config(env_kwargs),
                       "settings": asdict(settings or OracleSettings()),
                       "code": code_version()}, sort_keys=True)
    return hashlib.sha256(blob.encode()).hexdigest()[:24]


def _load(path: Path, key: str) -> OracleResult | None:
    try:
        d = json.loads(path.read_text())
    except (OSError, ValueError):
        return None
    if d.get("key") != key:
        return None
    try:
        return OracleResult.from_json(d)
    except (TypeError, ValueError, KeyError):
        return None


def _store(path: Path, result: OracleResult) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(f".tmp{os.getpid()}")
    tmp.write_text(json.dumps(result.to_json(), allow_nan=False))
    os.replace(tmp, path)  # atomic: a concurrent reader never sees half a file


# ================================================================= the optimiser ==
def oracle_schedule(
    params: LanderParams,
    env_kwargs: Mapping[str, Any] | None = None,
    settings: OracleSettings | None = None,
    *,
    cache: bool | str | Path = True,
    on_generation: Callable[[int, float], None] | None = None,
) -> OracleResult:
    """The optimised open-loop schedule of the landing ``params`` (loaded from the cache when
    there). ``env_kwargs`` are the environment's arguments (those of :data:`ORACLE_ENV_KEYS`
    count; the defaults are the benchmark's). ``cache``: True (the default folder,
    :func:`cache_dir`), a folder, or False. ``on_generation(generation, best_return)`` is
    called after each generation."""
    settings = settings or OracleSettings()
    env = _env_config(env_kwargs)
    key = oracle_key(params, env, settings)
    path: Path | None = None
    if cache is not False:
        folder = cache_dir() if cache is True else Path(cache)
        path = folder / f"{key}.json"
        hit = _load(path, key)
        if hit is not None:
            return hit
    result = _optimise(params, env, settings, key, on_generation)
    if path is not None:
        _store(path, result)
    return result


@dataclass
class _Run:
    """One CMA-ES instance: its schedule (base), the strategy, its best return so far."""

    sched: Schedule
    es: Any
    best: float


def _optimise(params: LanderParams, env: dict[str, Any], settings: OracleSettings, key: str,
              on_generation: Callable[[int, float], None] | None) -> OracleResult:
    import cma  # noqa: PLC0415

    t0 = time.perf_counter()
    bases = base_schedules(params, env, settings.plans)
    sim = _Simulator(params, env)
    best_base = bases[0]
    best_x: np.ndarray | None = None
    best_return = best_base.episode_return
    best_sched: Schedule | None = None
    history = [best_return]
    evaluations = len(bases)

    rng = np.random.default_rng(settings.seed)
    runs: list[_Run] = []
    for base in bases[: settings.n_start_bases]:
        for mode, sigma in settings.starts:
            sched = Schedule(base, params, env, settings, mode)
            es = cma.CMAEvolutionStrategy(np.zeros(sched.dim), sigma, {
                "popsize": settings.popsize, "seed": np.nan, "verbose": -9,
                # a generator of our own: cma would otherwise seed numpy's global one
                "randn": lambda *shape, _r=rng: _r.standard_normal(shape),
                "maxiter": settings.max_generations, "tolfun": settings.tol / 10,
            })
            runs.append(_Run(sched, es, base.episode_return))

    stale = 0
    generation = 0
    for generation in range(1, settings.max_generations + 1):
        if generation == settings.prune_after + 1 and len(runs) > settings.keep:
            # successive halving: the budget goes to the instances in the best basins
            runs = sorted(runs, key=lambda r: -r.best)[: settings.keep]
            stale = 0
        live = [r for r in runs if not r.es.stop()]
        if not live:
            generation -= 1
            break
        asked = [np.array(r.es.ask()) for r in live]
        acts = np.concatenate([r.sched.actions(x) for r, x in zip(live, asked)])
        res = sim.run(acts)
        evaluations += len(acts)
        before = best_return
        j = 0
        for run, x in zip(live, asked):
            ret = res.returns[j: j + len(x)]
            j += len(x)
            run.es.tell(list(x), list(-ret))  # CMA-ES minimises
            i = int(np.argmax(ret))
            run.best = max(run.best, float(ret[i]))
            if ret[i] > best_return:
                best_return, best_x, best_sched = float(ret[i]), x[i].copy(), run.sched
        history.append(best_return)
        if on_generation is not None:
            on_generation(generation, best_return)
        stale = 0 if best_return > before + settings.tol else stale + 1
        if stale >= settings.patience and generation > settings.prune_after:
            break

    # the winner, replayed once more: its own episode's length and info
    if best_sched is None:
        actions, info, base_name = best_base.actions, best_base.info, best_base.name
    else:
        full = best_sched.actions(best_x)
        final = sim.run(full)
        evaluations += 1
        n = max(int(final.lengths[0]), 1)
        actions, info = full[0, :n].copy(), final.infos[0]
        base_name = best_sched.name
        best_return = float(final.returns[0])
        if not best_return >= best_base.episode_return:  # a replay is exact; never worse
            actions, info, base_name = best_base.actions, best_base.info, best_base.name
            best_return = best_base.episode_return
    return OracleResult(
        key=key, params=params.to_dict(), env=dict(env), settings=asdict(settings),
        actions=np.ascontiguousarray(actions), episode_return=best_return, info=dict(info),
        base=base_name, base_returns={b.name: b.episode_return for b in bases},
        evaluations=evaluations, generations=generation, history=history,
        wall_time_s=time.perf_counter() - t0,
    )


# ================================================================ progress, suite ==
def _progress(total: int, enabled: bool) -> Any:
    """A rich progress bar on stderr, or None (rich missing, disabled, nothing to do)."""
    if not enabled or total == 0:
        return None
    try:
        from rich.console import Console  # noqa: PLC0415
        from rich.progress import (  # noqa: PLC0415
            BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn,
            TimeRemainingColumn,
        )
    except ImportError:
        return None
    return Progress(TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(),
                    TimeElapsedColumn(), TimeRemainingColumn(),
                    console=Console(stderr=True), transient=False)


def oracle_schedules(
    jobs: Sequence[tuple[LanderParams, Mapping[str, Any]]],
    settings: OracleSettings | None = None,
    *,
    cache: bool | str | Path = True,
    progress: bool = True,
    label: str = "oracle",
) -> list[OracleResult]:
    """:func:`oracle_schedule` for each ``(params, env_kwargs)`` of ``jobs`` (identical landings
    once), with a progress bar over the landings still to optimise."""
    settings = settings or OracleSettings()
    keys = [oracle_key(p, e, settings) for p, e in jobs]
    unique: dict[str, tuple[LanderParams, Mapping[str, Any]]] = {}
    for k, job in zip(keys, jobs):
        unique.setdefault(k, job)
    folder = None if cache is False else (cache_dir() if cache is True else Path(cache))
    done: dict[str, OracleResult] = {}
    todo = []
    for k, (p, e) in unique.items():
        hit = _load(folder / f"{k}.json", k) if folder is not None else None
        if hit is not None:
            done[k] = hit
        else:
            todo.append(k)
    bar = _progress(len(todo), progress)
    if bar is None:
        for k in todo:
            done[k] = oracle_schedule(*unique[k], settings, cache=cache)
    else:
        with bar:
            task = bar.add_task(f"{label}: optimising", total=len(todo))
            for n, k in enumerate(todo):
                def gen(g: int, r: float, _n: int = n) -> None:
                    bar.update(task, description=f"{label}: landing {_n + 1}/{len(todo)}, "
                                                 f"generation {g}, best return {r:.4f}")
                done[k] = oracle_schedule(*unique[k], settings, cache=cache, on_generation=gen)
                bar.advance(task)
    return [done[k] for k in keys]


def oracle_suite(
    groups: Iterable[Any] | None = None,
    *,
    episodes: int = DEFAULT_ORACLE_EPISODES,
    settings: OracleSettings | None = None,
    cache: bool | str | Path = True,
    progress: bool = True,
) -> list[tuple[str, str, int, OracleResult]]:
    """The oracle of every landing of the evaluation suite (:data:`vrd_gym.evaluation.SUITE`, or
    ``groups``): ``episodes`` landings of a randomised scenario (its first ones), one of a
    deterministic scenario. Returns ``(group, case, episode index, result)`` per landing."""
    from .envs.vector import VRDLanderVectorEnv  # noqa: PLC0415
    from .evaluation import SUITE  # noqa: PLC0415

    if episodes < 1:
        raise ValueError(f"episodes = {episodes!r} must be at least 1")
    groups = list(SUITE.values()) if groups is None else list(groups)
    oracle_env = dict(OraclePolicy().env_kwargs)
    labels: list[tuple[str, str, int]] = []
    jobs: list[tuple[LanderParams, Mapping[str, Any]]] = []
    for group in groups:
        for sc in group.scenarios:
            n = episodes if sc.randomised else 1
            kwargs = {**dict(sc.env_kwargs), **oracle_env}
            vec = VRDLanderVectorEnv(n, parallel=False, **kwargs)
            vec.reset(seed=sc.seed)  # the same draws as the evaluation's episodes
            for i, p in enumerate(vec.params):
                labels.append((group.name, sc.name, i))
                jobs.append((p, kwargs))
    results = oracle_schedules(jobs, settings, cache=cache, progress=progress,
                               label="oracle suite")
    return [(*lab, r) for lab, r in zip(labels, results)]


def return_gap(returns: Sequence[float], oracle_returns: Sequence[float]) -> float:
    """The mean return gap to the oracle over the episodes both ran (the first
    ``min(len(returns), len(oracle_returns))``: the same seeds): ``mean(R - R_oracle)``, <= 0
    for any policy of the same actuators (up to the optimiser's reach)."""
    n = min(len(returns), len(oracle_returns))
    if n == 0:
        return math.nan
    return float(np.mean(np.asarray(returns[:n], float) - np.asarray(oracle_returns[:n], float)))


# ==================================================================== the policy ==
class OraclePolicy(Policy):
    """The oracle as a :class:`~vrd_gym.baselines.Policy`: replays each episode's optimised
    open-loop schedule.

    It must be told the episodes' parameters before their first step:
    ``set_episodes(params, env_kwargs)`` (after ``reset(n)``) looks up or computes the schedule
    of each (a progress bar over the landings to optimise) and restarts the replay.

    Args:
        settings: the optimiser's settings.
        cache: True (the default folder), a folder, or False.
        progress: show a progress bar while optimising.
        max_episodes: the episodes of a randomised scenario the oracle runs (the evaluation runs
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
        self._env = {"spring": spring, "action_mode": "damping+ratchet", "c_min": float(c_min),
                     "c_max": float(c_max), "ctrl_dt": float(ctrl_dt)}
        _env_config(self._env)  # a bad range fails here, not at the first episode
        self.results: list[OracleResult] = []
        self._schedules: list[np.ndarray] = []
        self._k = 0

    @property
    def env_kwargs(self) -> Mapping[str, Any]:
        return MappingProxyType(dict(self._env))

    def set_episodes(self, params: Sequence[LanderParams],
                     env_kwargs: Mapping[str, Any] | None = None) -> None:
        """The coming episodes' parameters (one per row of the observation batches) and the
        environment's arguments (as the environment was built: the policy's own override)."""
        env = {**dict(env_kwargs or {}), **self._env}
        self.results = oracle_schedules([(p, env) for p in params], self.settings,
                                        cache=self.cache, progress=self.progress,
                                        label=self.name)
        self._schedules = [r.actions for r in self.results]
        self._k = 0

    def reset(self, n: int = 1) -> None:
        self._k = 0
        if len(self._schedules) != n:  # schedules of another batch: not these episodes'
            self._schedules = []
            self.results = []

    def act(self, obs: np.ndarray) -> np.ndarray:
        o = np.asarray(obs)
        n = 1 if o.ndim == 1 else o.shape[0]
        if len(self._schedules) != n:
            raise RuntimeError(
                "the oracle needs the episodes' parameters: call set_episodes(params, "
                "env_kwargs) after reset(n) (the evaluation does it for policies with this "
                "method)")
        k = self._k
        self._k += 1
        a = np.array([s[min(k, len(s) - 1)] for s in self._schedules])
        return a[0] if o.ndim == 1 else a


# ================================================================== command line ==
def main(argv: Sequence[str] | None = None) -> int:
    """``python -m vrd_gym.oracle``: the suite's oracle, with its statistics."""
    import argparse  # noqa: PLC0415

    parser = argparse.ArgumentParser(prog="python -m vrd_gym.oracle",
                                     description="the oracle of every landing of the suite")
    parser.add_argument("--episodes", type=int, default=DEFAULT_ORACLE_EPISODES, metavar="N",
                        help="landings of a randomised scenario (default "
                             f"{DEFAULT_ORACLE_EPISODES})")
    parser.add_argument("--suite", default="all", metavar="GROUP",
                        help="scenario group(s), comma-separated, or all")
    parser.add_argument("--no-cache", action="store_true", help="optimise again, store nothing")
    parser.add_argument("--json", metavar="FILE", help="write every landing's statistics here")
    args = parser.parse_args(argv)
    from .evaluation import resolve_suite  # noqa: PLC0415

    t0 = time.perf_counter()
    rows = oracle_suite(resolve_suite(args.suite), episodes=args.episodes,
                        cache=not args.no_cache)
    wall = time.perf_counter() - t0
    out = []
    for group, case, i, r in rows:
        h_name, h_ret = r.best_heuristic
        out.append({"group": group, "case": case, "episode": i, "key": r.key,
                    "return": r.episode_return,
                    "best_heuristic": h_name, "heuristic_return": h_ret, "base": r.base,
                    "evaluations": r.evaluations, "generations": r.generations,
                    "converged_generation": r.converged_generation(),
                    "optimise_time_s": r.wall_time_s, "from_cache": r.from_cache})
    fresh = list({o["key"]: o for o in out if not o["from_cache"]}.values())  # identical once
    print(f"{'group':<12} {'case':<10} {'ep':>3} {'oracle':>9} {'heuristic':>10} "
          f"{'best heuristic':<21} {'evals':>6} {'gens':>5} {'conv':>5} {'time':>6}")
    for o in out:
        print(f"{o['group']:<12} {o['case']:<10} {o['episode']:>3} {o['return']:>9.4f} "
              f"{o['heuristic_return']:>10.4f} {o['best_heuristic']:<21} {o['evaluations']:>6} "
              f"{o['generations']:>5} {o['converged_generation']:>5} "
              f"{o['optimise_time_s']:>5.1f}s")
    gain = [o["return"] - o["heuristic_return"] for o in out]
    print(f"\n{len(out)} landings ({len(fresh)} optimised now, the others identical or from "
          "the cache) in "
          f"{wall:.1f} s; oracle - best heuristic: mean {np.mean(gain):+.4f}, "
          f"min {np.min(gain):+.4f}, max {np.max(gain):+.4f}")
    if fresh:
        print(f"optimised now: {np.mean([o['evaluations'] for o in fresh]):.0f} episodes "
              f"simulated per landing on average, "
              f"{np.mean([o['generations'] for o in fresh]):.1f} generations, within 1e-3 of "
              f"the final return after {np.mean([o['converged_generation'] for o in fresh]):.1f}")
    if args.json:
        Path(args.json).write_text(json.dumps(json_safe(out), indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
