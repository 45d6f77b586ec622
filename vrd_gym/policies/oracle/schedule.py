"""The oracle's schedules: the bases it starts from and the parametrised schedule around a base.

A *base* is the realised action sequence of a heuristic controller of the leg on this very
landing (one closed-loop :func:`~vrd_gym.policies.rollout`) or a constant-force plan computed
from the episode's parameters (:func:`constant_force_plan`). A :class:`Schedule` changes its
base by a damping offset, piecewise linear through knots over the base's deceleration phase,
and a shift of the step from which the ratchet is engaged; a zero offset gives back the base.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ...envs import EnvConfig
from ...params import LanderParams
from ..base import Policy
from ..episodes import rollout
from ..heuristics import HeuristicPolicy
from ..registry import make_policy, policy_names
from .settings import MODES, OracleSettings, oracle_env

__all__ = [
    "BaseSchedule",
    "Schedule",
    "base_schedules",
    "constant_force_plan",
    "hat_weights",
]


def held_to(actions: np.ndarray, steps: int) -> np.ndarray:
    """``actions`` as ``steps`` rows: an episode that ended early holds its last action."""
    a = actions
    if len(a) < steps:
        a = np.vstack([a, np.repeat(a[-1:], steps - len(a), axis=0)])
    return a[:steps].copy()


class ScheduleReplay:
    """A policy that replays one open-loop schedule per episode of its batch (``_schedules``,
    set by its ``plan``): ``reset(n)`` rewinds them, ``act`` gives each episode its next action
    (the last one held once a schedule ends)."""

    #: The policy's name in the error of an ``act`` without schedules for the batch.
    _replay_name = "the oracle"
    _schedules: list[np.ndarray]
    _k: int
    results: list[Any]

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
                f"{self._replay_name} needs the episodes' parameters: call plan(params, config) "
                "after reset(n) (a rollout does it for a policy with needs_episode_parameters)")
        k = self._k
        self._k += 1
        a = np.array([s[min(k, len(s) - 1)] for s in self._schedules])
        return a[0] if o.ndim == 1 else a


@dataclass
class BaseSchedule:
    """A schedule the optimisation may start from: its realised actions and their outcome."""

    name: str
    actions: np.ndarray  # (steps, 2), one row per control step of the episode
    episode_return: float
    info: dict[str, Any]


def _matching_heuristic(name: str, env: Mapping[str, Any]) -> Policy:
    h = make_policy(name)
    # The benchmark's heuristics are built for the default command range; a different range
    # (a test's larger c_max) is given to the controller so that its commands mean the same.
    if isinstance(h, HeuristicPolicy) and \
            (h.c_min, h.c_max, h.ctrl_dt) != (env["c_min"], env["c_max"], env["ctrl_dt"]):
        h.c_min, h.c_max, h.ctrl_dt = env["c_min"], env["c_max"], env["ctrl_dt"]
    return h


def closed_loop_base(policy: Policy, params: LanderParams,
                     env: Mapping[str, Any]) -> BaseSchedule:
    """One closed-loop episode of ``policy`` on ``params``; its actions as the environment
    realises them (the damping command clipped to [-1, 1], the ratchet engaged or not: an
    identical replay, and a clean schedule to start from)."""
    run = rollout(policy, EnvConfig(**env), params=params, record_actions=True, parallel=False)
    if run.actions is None:  # record_actions=True records them
        raise RuntimeError("the rollout recorded no actions")
    a = run.actions[0, : int(run.lengths[0])].copy()
    a[:, 0] = np.clip(a[:, 0], -1.0, 1.0)
    a[:, 1] = np.where(a[:, 1] > 0.0, 1.0, -1.0)
    return BaseSchedule(policy.name, a, float(run.returns[0]), run.infos[0])


def constant_force_plan(params: LanderParams, config: EnvConfig | None = None,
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
    return _plan(params, oracle_env(config), stroke_fraction, hold)


def _plan(p: LanderParams, env: Mapping[str, Any], stroke_fraction: float,
          hold: bool) -> np.ndarray:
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


def base_schedules(params: LanderParams, config: EnvConfig | None = None,
                   plans: Sequence[float] = OracleSettings.plans) -> list[BaseSchedule]:
    """Every heuristic controller's realised schedule on ``params`` (those written for its leg,
    the registered group ``heuristics``), and the constant-force plans for the stroke fractions
    ``plans``, each with its outcome; best return first."""
    env = oracle_env(config)
    out = []
    for name in policy_names("heuristics"):
        h = _matching_heuristic(name, env)
        # a controller written for another spring model is not one of this leg's
        if h.env_overrides.get("spring", params.spring_model) == params.spring_model:
            out.append(closed_loop_base(h, params, env))
    if plans:
        variants = [(f, hold) for hold in (False, True) for f in plans]
        acts = np.stack([_plan(params, env, f, hold) for f, hold in variants])
        run = rollout(acts, EnvConfig(**env), params=params, parallel=False)
        for (f, hold), a, n, info in zip(variants, acts, run.lengths, run.infos,
                                              strict=True):
            name = f"constant-force-plan-{f:g}" + ("-hold" if hold else "")
            out.append(BaseSchedule(name, a[: max(int(n), 1)].copy(),
                                    float(info["episode_return"]), info))
    out.sort(key=lambda b: -b.episode_return)
    return out


class Schedule:
    """The parametrised schedule around a base.

    ``x`` has ``n_knots + 1`` components: the damping offsets at the knots and the ratchet's
    shift in mean knot spacings. ``mode="scale"``: an offset is the natural log of the factor
    on ``c + c_ref`` (the damper's force scaled)::

        c(t) = (c_base(t) + c_ref) exp(delta(t)) - c_ref,   clipped to the commanded range

    (``c_ref`` a small fraction of the range: a uniform offset scales the damper's force
    uniformly over the stroke, where an offset of the command would act mostly where the
    damping is small); ``mode="shift"``: it is added to the damping command in action units
    (reaches an open damper's neighbourhood, which scaling does slowly).
    """

    def __init__(self, base: BaseSchedule, params: LanderParams, env: Mapping[str, Any],
                 settings: OracleSettings, mode: str = "scale"):
        if mode not in MODES:
            raise ValueError(f"mode = {mode!r} is not one of {', '.join(MODES)}")
        self.mode = mode
        steps = int(env["max_episode_steps"])
        self.base = held_to(base.actions, steps)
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
        self.weights = hat_weights(np.arange(steps) * self.dt, self.knots_s)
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


def hat_weights(t: np.ndarray, knots: np.ndarray) -> np.ndarray:
    """Piecewise-linear interpolation weights ``(len(t), len(knots))``, constant past the ends."""
    w = np.zeros((t.size, knots.size))
    j = np.clip(np.searchsorted(knots, t, side="right") - 1, 0, knots.size - 2)
    lo, hi = knots[j], knots[j + 1]
    frac = np.clip((t - lo) / (hi - lo), 0.0, 1.0)
    rows = np.arange(t.size)
    w[rows, j] = 1.0 - frac
    w[rows, j + 1] += frac
    return w
