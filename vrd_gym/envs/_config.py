"""The validated settings shared by the single and the vector environment.

:class:`EnvConfig` (public as ``vrd_gym.envs.EnvConfig``) checks every constructor argument (a
bad one raises ValueError naming it), builds the spaces and the observation layout, and fills
the per-lander row of the compiled step (``_step.F_*``) for an episode's parameters. It is the
one object that carries an environment configuration: the environments take it as
``config=`` (or the same settings as keywords, not both), and the policies and the benchmark
pass it around instead of keyword dictionaries (:meth:`EnvConfig.replace` derives one from
another).
"""

from __future__ import annotations

import inspect
import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from gymnasium import spaces

from ..params import SPRING_MODELS, LanderParams, ParamsCache
from ..physics import kernel as K
from ..physics import laws
from ..physics.metrics import (
    BOOL_METRICS,
    METRIC_NAMES as _METRIC_NAMES,
    metrics_from_acc,
)
from ..simulation import DEFAULT_SIM_DT, LanderBatch
from . import _step as S
from .domain import Domain, DomainSpec
from .observation import PARAM_CHANNELS, ObservationLayout, lander_observation_layout

__all__ = [
    "DEFAULT_C_MAX",
    "DEFAULT_C_MIN",
    "DEFAULT_CTRL_DT",
    "DEFAULT_MAX_EPISODE_STEPS",
    "EnvConfig",
]

#: Control interval [s].
DEFAULT_CTRL_DT = 1e-3
#: Lowest commanded hinge damping [N m s/rad]: the damper fully open.
DEFAULT_C_MIN = 0.0
#: Highest commanded hinge damping [N m s/rad]; see VRDLanderEnv's docstring for the derivation.
DEFAULT_C_MAX = 0.2
#: Episode length limit in control steps (1.5 s at the default 1 ms): the deceleration, the
#: rebound's flight and the secondary impact of a passive landing on Earth all fit.
DEFAULT_MAX_EPISODE_STEPS = 1500
#: Settled: the condition must hold this long [s] ...
DEFAULT_SETTLE_TIME = 0.1
#: ... with the kinetic energy below this fraction of the touchdown kinetic energy ...
DEFAULT_SETTLE_ENERGY_FRACTION = 0.01
#: ... and the foot at most this high above the undeformed ground [m].
DEFAULT_SETTLE_CLEARANCE = 0.01
#: Reward weights (see the Rewards section of VRDLanderEnv).
DEFAULT_WEIGHTS = {"w_peak": 1.0, "w_rebound": 1.0, "w_bottom": 1.0, "w_crash": 10.0}

#: Scales of the privileged parameter observations (observe_params=True), from the layout.
PARAM_OBS_SCALES: tuple[tuple[str, float], ...] = tuple(
    (name, scale) for name, scale, _unit, _what in PARAM_CHANNELS
)
assert len(PARAM_OBS_SCALES) == S.N_PARAM_OBS

#: The metrics of the physics core, by name (DropMetrics' fields), in the last step's info.
METRIC_NAMES = _METRIC_NAMES
#: The keys of an episode's info, in order: DropMetrics' and the env's own.
INFO_KEYS: tuple[str, ...] = METRIC_NAMES + (
    "rebound_over_stroke", "settled", "is_success", "episode_return",
)
_FLOAT_METRIC_COLS = np.array([k for k, name in enumerate(METRIC_NAMES) if name not in BOOL_METRICS])
_BOOL_METRIC_COLS = np.array([k for k, name in enumerate(METRIC_NAMES) if name in BOOL_METRICS])
_FLOAT_INFO = tuple(METRIC_NAMES[k] for k in _FLOAT_METRIC_COLS) + (
    "rebound_over_stroke", "episode_return",
)
_BOOL_INFO = tuple(METRIC_NAMES[k] for k in _BOOL_METRIC_COLS) + ("settled", "is_success")
_INFO_ROW = [(_FLOAT_INFO + _BOOL_INFO).index(key) for key in INFO_KEYS]  # key -> buffer row
_INFO_ORDER = tuple(k for key in INFO_KEYS for k in (key, f"_{key}"))  # _add_info's order
# the compiled laws' Python forms (the same IEEE arithmetic, without a compiled call)
_penalty = S.penalty.py_func
_kinetic_energy = laws.kinetic_energy.py_func


def _number(name: str, value: Any, *, low: float = -math.inf, low_open: bool = False,
            high: float = math.inf) -> float:
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.number)):
        raise ValueError(f"{name} must be a number; got {value!r}")
    x = float(value)
    ok = math.isfinite(x) and (x > low if low_open else x >= low) and x <= high
    if not ok:
        lo = "(" if low_open else "["
        hi = "inf)" if math.isinf(high) else f"{high:g}]"
        raise ValueError(f"{name} = {value!r} is outside its valid range {lo}{low:g}, {hi}")
    return x


def _spec(name: str, value: Any) -> Any:
    """A value or (low, high) range argument, in the domain's form."""
    if isinstance(value, list):
        value = tuple(value)
    if isinstance(value, tuple):
        if len(value) != 2:
            raise ValueError(f"{name} = {value!r} must be a number or a (low, high) range")
        lo = _number(f"{name}[0]", value[0], low=0.0)
        hi = _number(f"{name}[1]", value[1], low=0.0)
        if lo > hi:
            raise ValueError(f"{name} = {value!r}: low must not exceed high")
        return (lo, hi)
    return _number(name, value, low=0.0)


def _same(value: Any, default: Any) -> bool:
    """``value`` is the default (equal and of the same type: 0 is not False)."""
    if value is default:
        return True
    if isinstance(value, np.ndarray) or type(value) is not type(default):
        return False
    return bool(value == default)


class EnvConfig:
    """Every setting of a VRD lander environment, validated.

    The arguments are those of :class:`~vrd_gym.envs.lander.VRDLanderEnv` (its Arguments table)
    but ``render_mode``. The configuration is immutable: :meth:`replace` gives a new one with
    some settings changed, :attr:`kwargs` the settings that differ from the defaults.

    ```python
    >>> from vrd_gym.envs import EnvConfig, VRDLanderVectorEnv
    >>> cfg = EnvConfig(domain="table5", w_crash=5.0)
    >>> cfg.replace(spring="linear")
    EnvConfig(spring='linear', domain='table5', w_crash=5.0)
    >>> VRDLanderVectorEnv(4, config=cfg).config is cfg
    True

    ```
    """

    def __init__(
        self,
        *,
        action_mode: str = "damping+ratchet",
        spring: str | None = None,
        damped: bool | None = None,
        domain: DomainSpec = "nominal",
        drop_height: float | tuple[float, float] | None = None,
        touchdown_velocity: float | tuple[float, float] | None = None,
        params: LanderParams | None = None,
        c_min: float = DEFAULT_C_MIN,
        c_max: float = DEFAULT_C_MAX,
        ctrl_dt: float = DEFAULT_CTRL_DT,
        sim_dt: float = DEFAULT_SIM_DT,
        w_peak: float = DEFAULT_WEIGHTS["w_peak"],
        w_rebound: float = DEFAULT_WEIGHTS["w_rebound"],
        w_bottom: float = DEFAULT_WEIGHTS["w_bottom"],
        w_crash: float = DEFAULT_WEIGHTS["w_crash"],
        observe_params: bool = False,
        sensor_noise: float | Sequence[float] = 0.0,
        settle_time: float = DEFAULT_SETTLE_TIME,
        settle_energy_fraction: float = DEFAULT_SETTLE_ENERGY_FRACTION,
        settle_clearance: float = DEFAULT_SETTLE_CLEARANCE,
        max_episode_steps: int | None = DEFAULT_MAX_EPISODE_STEPS,
    ):
        self._arguments: dict[str, Any] = {
            name: value for name, value in locals().items() if name in _ARGUMENT_NAMES
        }
        if action_mode not in S.ACTION_MODES:
            raise ValueError(
                f"action_mode = {action_mode!r} is not one of {', '.join(S.ACTION_MODES)}"
            )
        self.action_mode = action_mode
        self.mode_code = S.ACTION_MODES[action_mode]

        overrides: dict[str, Any] = {}
        if spring is not None:
            if spring not in SPRING_MODELS:
                raise ValueError(f"spring = {spring!r} is not one of {', '.join(SPRING_MODELS)}")
            overrides["spring_model"] = spring
        if damped is not None:
            if not isinstance(damped, (bool, np.bool_)):
                raise ValueError(f"damped must be True or False; got {damped!r}")
            overrides["damped"] = bool(damped)
        if drop_height is not None and touchdown_velocity is not None:
            raise ValueError("drop_height and touchdown_velocity are exclusive; give one of them")
        if drop_height is not None:
            overrides["drop_height_m"] = _spec("drop_height", drop_height)
        if touchdown_velocity is not None:
            overrides["touchdown_velocity_m_s"] = _spec("touchdown_velocity", touchdown_velocity)
        if params is not None and not isinstance(params, LanderParams):
            raise ValueError(f"params must be a LanderParams or None; got {params!r}")
        self.domain = Domain(domain, params, overrides, where="domain")

        self.c_min = _number("c_min", c_min, low=0.0)
        self.c_max = _number("c_max", c_max, low=self.c_min, low_open=True)
        self.sim_dt = _number("sim_dt", sim_dt, low=0.0, low_open=True, high=1e-2)
        self.ctrl_dt = _number("ctrl_dt", ctrl_dt, low=0.0, low_open=True, high=1.0)
        n_sub = round(self.ctrl_dt / self.sim_dt)
        if n_sub < 1 or abs(n_sub * self.sim_dt - self.ctrl_dt) > 1e-9 * self.ctrl_dt:
            raise ValueError(
                f"ctrl_dt = {ctrl_dt!r} must be a whole multiple (at least 1) of "
                f"sim_dt = {sim_dt!r}"
            )
        self.n_substeps = int(n_sub)
        self.weights = {
            "w_peak": _number("w_peak", w_peak),
            "w_rebound": _number("w_rebound", w_rebound),
            "w_bottom": _number("w_bottom", w_bottom),
            "w_crash": _number("w_crash", w_crash),
        }
        if not isinstance(observe_params, (bool, np.bool_)):
            raise ValueError(f"observe_params must be True or False; got {observe_params!r}")
        self.observe_params = bool(observe_params)
        layout = lander_observation_layout(self.c_max, self.observe_params)
        self.observation_layout: ObservationLayout = layout
        noise = np.asarray(sensor_noise, dtype=np.float64)
        if noise.ndim == 0:  # the continuous sensors
            noise = np.array([float(noise) if ch.sensor else 0.0
                              for ch in layout.channels[: S.N_BASE_OBS]])
        if noise.shape != (S.N_BASE_OBS,) or not np.all(np.isfinite(noise)) or np.any(noise < 0):
            raise ValueError(
                f"sensor_noise = {sensor_noise!r} must be a standard deviation >= 0 or "
                f"{S.N_BASE_OBS} of them (one per sensor channel)"
            )
        self.sensor_noise: np.ndarray | None = noise if np.any(noise > 0) else None
        self.settle_time = _number("settle_time", settle_time, low=0.0)
        self.settle_energy_fraction = _number(
            "settle_energy_fraction", settle_energy_fraction, low=0.0
        )
        self.settle_clearance = _number("settle_clearance", settle_clearance)
        if max_episode_steps is not None:
            if isinstance(max_episode_steps, (bool, np.bool_)) or not isinstance(
                max_episode_steps, (int, np.integer)
            ) or max_episode_steps < 1:
                raise ValueError(
                    f"max_episode_steps = {max_episode_steps!r} must be a positive integer or None"
                )
            max_episode_steps = int(max_episode_steps)
        self.max_episode_steps = max_episode_steps
        self.settle_steps = max(1, math.ceil(self.settle_time / self.ctrl_dt - 1e-9))

        self.obs_dim = layout.dim
        assert self.obs_dim == S.N_BASE_OBS + (S.N_PARAM_OBS if self.observe_params else 0)
        self.obs_low = layout.low
        self.obs_high = layout.high
        self._row_of = ParamsCache(self._compute_row)  # a repeated parameter set: one copy

    # -------------------------------------------------------------- the arguments --
    @property
    def arguments(self) -> dict[str, Any]:
        """Every constructor argument, as given (defaults included); a copy."""
        return dict(self._arguments)

    @property
    def kwargs(self) -> dict[str, Any]:
        """The constructor arguments that differ from their defaults: ``EnvConfig(**kwargs)``
        is this configuration."""
        return {k: v for k, v in self._arguments.items() if not _same(v, _DEFAULTS[k])}

    def replace(self, **changes: Any) -> EnvConfig:
        """A new configuration: this one with ``changes`` (constructor arguments) applied."""
        unknown = [k for k in changes if k not in _ARGUMENT_NAMES]
        if unknown:
            raise ValueError(f"unknown environment argument(s) {', '.join(map(repr, unknown))}; "
                             f"valid: {', '.join(_ARGUMENT_NAMES)}")
        return EnvConfig(**{**self._arguments, **changes})

    @classmethod
    def resolve(cls, config: EnvConfig | None, **keywords: Any) -> EnvConfig:
        """The configuration of an environment built with ``config=`` or with keywords: the
        given ``config`` (every keyword must then be at its default: one or the other, not
        both), else ``EnvConfig(**keywords)``."""
        if config is None:
            return cls(**keywords)
        if not isinstance(config, EnvConfig):
            raise ValueError(f"config must be an EnvConfig or None; got {config!r}")
        given = [k for k, v in keywords.items() if not _same(v, _DEFAULTS[k])]
        if given:
            raise ValueError(f"give config= or the environment keywords, not both; got config= "
                             f"and {', '.join(f'{k}={keywords[k]!r}' for k in given)}")
        return config

    @property
    def time_limit_s(self) -> float:
        """The episode's time limit [s]: ``max_episode_steps`` control steps (inf: none)."""
        steps = self.max_episode_steps
        return math.inf if steps is None else steps * self.ctrl_dt

    def __repr__(self) -> str:
        return f"EnvConfig({', '.join(f'{k}={v!r}' for k, v in self.kwargs.items())})"

    # ------------------------------------------------------------------------- spaces --
    def action_space(self) -> spaces.Box:
        return spaces.Box(-1.0, 1.0, (2,), np.float32)

    def observation_space(self) -> spaces.Box:
        return spaces.Box(self.obs_low.copy(), self.obs_high.copy(), dtype=np.float32)

    # ---------------------------------------------------------------------- episodes --
    def fill_row(self, f: np.ndarray, p: LanderParams) -> None:
        """Set lander row ``f`` (length ``N_F``) for a new episode with parameters ``p``."""
        f[:] = self._row_of(p)

    def _compute_row(self, p: LanderParams) -> np.ndarray:
        f = np.zeros(S.N_F)
        f[S.EnvRow.CMIN] = self.c_min
        f[S.EnvRow.CMAX] = self.c_max
        f[S.EnvRow.CPASSIVE] = p.effective_hinge_damping
        f[S.EnvRow.BEST] = p.best_possible_deceleration_m_s2
        f[S.EnvRow.STROKE] = p.available_stroke_m
        f[S.EnvRow.WPEAK] = self.weights["w_peak"]
        f[S.EnvRow.WREB] = self.weights["w_rebound"]
        f[S.EnvRow.WBOT] = self.weights["w_bottom"]
        f[S.EnvRow.WCRASH] = self.weights["w_crash"]
        f[S.EnvRow.NSUB] = self.n_substeps
        f[S.EnvRow.SIMDT] = self.sim_dt
        f[S.EnvRow.CTRLDT] = self.ctrl_dt
        f[S.EnvRow.MODE] = self.mode_code
        f[S.EnvRow.G] = p.gravity_m_s2
        f[S.EnvRow.S] = p.leg_length_m
        f[S.EnvRow.TH0] = p.rest_angle_rad
        f[S.EnvRow.PHI_END] = p.stroke_angle_rad
        a = p.leg_com_distance_m
        f[S.EnvRow.MT] = p.total_mass_per_leg_kg
        f[S.EnvRow.MLA] = p.leg_mass_kg * a
        f[S.EnvRow.J] = p.leg_mass_kg * a * a + p.leg_inertia_about_com_kgm2
        ke0 = _kinetic_energy(p.total_mass_per_leg_kg, f[S.EnvRow.MLA], f[S.EnvRow.J],
                              math.cos(p.rest_angle_rad), -p.touchdown_speed_m_s, 0.0)
        f[S.EnvRow.KE_SETTLE] = self.settle_energy_fraction * ke0
        f[S.EnvRow.CLEAR_SETTLE] = self.settle_clearance
        f[S.EnvRow.STEPS_SETTLE] = self.settle_steps
        f[S.EnvRow.MAX_STEPS] = self.max_episode_steps or 0
        f[S.EnvRow.C_NOW] = self.c_min
        if self.observe_params:
            for k, (name, scale) in enumerate(PARAM_OBS_SCALES):
                f[S.EnvRow.XPARAM + k] = min(max(getattr(p, name) / scale, 0.0), S.OBS_BOUND)
        return f

    def add_noise(self, obs: np.ndarray, rng: np.random.Generator) -> None:
        """Add the sensor noise to one observation in place (then saturate it at the bounds)."""
        noise = self.sensor_noise
        if noise is None:
            return
        draw = noise * rng.standard_normal(S.N_BASE_OBS)
        base = obs[: S.N_BASE_OBS]
        base += draw.astype(np.float32)
        np.clip(base, self.obs_low[: S.N_BASE_OBS], self.obs_high[: S.N_BASE_OBS], out=base)

    def episode_info(self, batch: LanderBatch, f: np.ndarray, i: int) -> dict[str, Any]:
        """Every metric of lander ``i``'s episode (DropMetrics' names) plus the env's own.

        The env's own keys: ``rebound_over_stroke`` (the rebound term of the return),
        ``settled``, ``is_success`` (neither bottomed out nor crashed) and ``episode_return``
        (minus the weighted metrics: what the rewards of the episode add up to).
        """
        return self._episode_info(batch, f, i, float(self._energies(batch, f, [i])[0]))

    def vector_episode_infos(
        self, batch: LanderBatch, f: np.ndarray, indices: np.ndarray
    ) -> dict[str, np.ndarray]:
        """:meth:`episode_info` of the landers ``indices`` as vector infos: every key an array
        over the whole batch with its ``_key`` mask (True at ``indices``), in the layout
        Gymnasium's ``VectorEnv._add_info`` gives, computed in one compiled pass instead of per
        lander and key (the keys of one dtype share one buffer)."""
        n = batch.n
        idx = np.asarray(indices, dtype=np.intp)
        floats = np.zeros((len(_FLOAT_INFO), n))
        flags = np.zeros((len(_BOOL_INFO), n), dtype=np.bool_)
        S.episode_infos(idx, batch.state, batch.acc, batch.param_rows, batch.tables.array,
                        batch.damping, batch.sim_dt, f, batch.state0, batch.drop_constants,
                        batch.energy0, _FLOAT_METRIC_COLS, _BOOL_METRIC_COLS, floats, flags)
        masks = np.zeros((len(INFO_KEYS), n), dtype=np.bool_)
        masks[:, idx] = True
        rows = list(floats) + list(flags)  # in _FLOAT_INFO + _BOOL_INFO order
        values = [rows[r] for r in _INFO_ROW]
        return dict(zip(_INFO_ORDER, [x for pair in zip(values, list(masks)) for x in pair]))

    @staticmethod
    def _energies(batch: LanderBatch, f: np.ndarray, indices: Sequence[int]) -> np.ndarray:
        """Energy now (kinetic + potential + elastic) of landers ``indices``, one kernel call."""
        idx = np.asarray(indices, dtype=np.intp)
        batch.damping[idx] = f[idx, S.EnvRow.CPASSIVE] + f[idx, S.EnvRow.C_NOW]
        energy = np.zeros((idx.size, len(K.Energy)))
        K.energy_batch(batch.state[idx], batch.param_rows[idx], batch.tables.array,
                       batch.damping[idx], batch.sim_dt, energy)
        return energy.sum(axis=1)

    def _episode_info(self, batch: LanderBatch, f: np.ndarray, i: int,
                      energy_now: float) -> dict[str, Any]:
        row = f[i]
        m = metrics_from_acc(batch.params[i], batch.acc[i], batch.state0[i],
                             float(batch.energy0[i]), energy_now)
        info: dict[str, Any] = {name: getattr(m, name) for name in METRIC_NAMES}
        p = batch.params[i]
        info["rebound_over_stroke"] = m.rebound_height / p.available_stroke_m
        info["settled"] = bool(row[S.EnvRow.SETTLED])
        info["is_success"] = not (m.bottomed_out or m.crashed)
        info["episode_return"] = -self.weighted_metrics(info)
        return info

    def weighted_metrics(self, info: Mapping[str, Any]) -> float:
        """w_peak peak_over_best + w_rebound rebound / stroke + w_bottom bottomed_out
        + w_crash crashed: minus the episode's return."""
        w = self.weights
        return float(_penalty(
            w["w_peak"], w["w_rebound"], w["w_bottom"], w["w_crash"],
            float(info["peak_over_best"]), float(info["rebound_over_stroke"]),
            float(info["bottomed_out"]), float(info["crashed"]),
        ))


#: The constructor arguments of EnvConfig, in order, and their defaults.
_DEFAULTS: dict[str, Any] = {
    name: p.default for name, p in inspect.signature(EnvConfig.__init__).parameters.items()
    if name != "self"
}
_ARGUMENT_NAMES: tuple[str, ...] = tuple(_DEFAULTS)
