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
from typing import Any, ClassVar

import numpy as np
from gymnasium import logger, spaces

from ..params import SPRING_MODELS, LanderParams, ParamsCache
from ..physics import laws
from ..physics.metrics import BOOL_METRICS
from ..physics.metrics import METRIC_NAMES as _METRIC_NAMES
from ..simulation import (
    DEFAULT_SIM_DT,
    ENERGY_TOLERANCE,
    MAX_SIM_DT,
    LanderBatch,
    check_sim_dt,
)
from . import _step as S
from .domain import Domain, DomainSpec, reset_options
from .observation import PARAM_CHANNELS, ObservationLayout, lander_observation_layout

__all__ = [
    "DEFAULT_C_MAX",
    "DEFAULT_C_MIN",
    "DEFAULT_CTRL_DT",
    "DEFAULT_MAX_EPISODE_STEPS",
    "FRICTION_LOCK_DEFLECTION",
    "MAX_DAMPING_NMS_PER_RAD",
    "MAX_SETTLE_CLEARANCE_M",
    "MAX_SETTLE_TIME_S",
    "MAX_SUBSTEPS_PER_STEP",
    "MAX_WEIGHT",
    "NEVER",
    "EnvConfig",
    "coerce_actions",
    "reset_options",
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
#: The largest damper time constant and ratchet engagement delay [s] (``damper_time_constant``,
#: ``ratchet_delay``): a second, hundreds of times what real actuators take.
MAX_ACTUATOR_DELAY_S = 1.0
#: The highest commanded damping ``c_max`` may be [N m s/rad]: 50 times the default, 55 times
#: what the damper alone needs to supply the whole foot force of the heaviest and fastest
#: Table 5 landing at touchdown (0.18 N m s/rad, see VRDLanderEnv). ``c_min`` lies in [0, it).
MAX_DAMPING_NMS_PER_RAD = 10.0
#: The most physics substeps one control step may take (``ctrl_dt / sim_dt``).
MAX_SUBSTEPS_PER_STEP = 100_000
#: The largest reward weight: a million times the default ones; beyond, a penalty could
#: overflow floating point.
MAX_WEIGHT = 1e6
#: The largest ``settle_time`` [s] (a day of simulated time) and ``settle_clearance`` [m] (four
#: leg lengths of Table 2 above the ground).
MAX_SETTLE_TIME_S = 86_400.0
MAX_SETTLE_CLEARANCE_M = 1.0
#: The value of an info entry that is undefined in the episode (DropMetrics' NaN): a time that
#: never came (``inversion_time``, ``deceleration_time`` without an inversion point,
#: ``bottom_out_time`` without a bottom-out) or a ratio whose denominator is zero or undefined
#: (``theoretical_best`` without a deceleration space, ``eta_E_eff``, ``eps_peak_vs_theoretical``
#: and ``eps_eta_vs_theoretical`` without a deceleration); the flags say which happened.
NEVER = math.inf
#: A landing is ``friction_locked`` when the ground has friction, the foot's load turned the leg
#: harder than the spring's preload (peak ground force x s cos theta_0 > M_0), and the leg still
#: turned less than this fraction of its full-stroke angle: the foot stuck and the leg could not
#: compress (the wedge of docs/model.md §10: friction above the foot's sticking ratio, at most
#: cot|theta_0|). No damping or ratchet command changes it.
FRICTION_LOCK_DEFLECTION = 0.02

#: Scales of the privileged parameter observations (observe_params=True), from the layout.
PARAM_OBS_SCALES: tuple[tuple[str, float], ...] = tuple(
    (name, scale) for name, scale, _unit, _what in PARAM_CHANNELS
)
if len(PARAM_OBS_SCALES) != S.N_PARAM_OBS:  # the layout and the step's row must agree
    raise RuntimeError(f"{len(PARAM_OBS_SCALES)} parameter channels, {S.N_PARAM_OBS} in the row")

#: The metrics of the physics core, by name (DropMetrics' fields), in the last step's info.
METRIC_NAMES = _METRIC_NAMES
#: The keys of an episode's info, in order: DropMetrics' and the env's own.
INFO_KEYS: tuple[str, ...] = METRIC_NAMES + (
    "rebound_over_stroke", "settled", "is_success", "friction_locked", "episode_return",
)
_FLOAT_METRIC_COLS = np.array(
    [k for k, name in enumerate(METRIC_NAMES) if name not in BOOL_METRICS])
_BOOL_METRIC_COLS = np.array([k for k, name in enumerate(METRIC_NAMES) if name in BOOL_METRICS])
_FLOAT_INFO = tuple(METRIC_NAMES[k] for k in _FLOAT_METRIC_COLS) + (
    "rebound_over_stroke", "episode_return",
)
_BOOL_INFO = tuple(METRIC_NAMES[k] for k in _BOOL_METRIC_COLS) + (
    "settled", "is_success", "friction_locked")
_INFO_ROW = [(_FLOAT_INFO + _BOOL_INFO).index(key) for key in INFO_KEYS]  # key -> buffer row
_ENERGY_ERROR_ROW = _FLOAT_INFO.index("energy_balance_error")
_ENERGY_INITIAL_ROW = _FLOAT_INFO.index("energy_initial")
_INFO_ORDER = tuple(k for key in INFO_KEYS for k in (key, f"_{key}"))  # _add_info's order
# the compiled laws' Python forms (the same IEEE arithmetic, without a compiled call)
_penalty = S.penalty.py_func
_kinetic_energy = laws.kinetic_energy.py_func


def _number(name: str, value: Any, *, low: float = -math.inf, low_open: bool = False,
            high: float = math.inf) -> float:
    lo = "(" if low_open else "["
    hi = "inf)" if math.isinf(high) else f"{high:g}]"
    valid = f"{lo}{low:g}, {hi}"
    if isinstance(value, (bool, np.bool_)) or not isinstance(
            value, (int, float, np.integer, np.floating)):
        raise ValueError(f"{name} must be a number in {valid}; got {value!r}")
    x = float(value)
    ok = math.isfinite(x) and (x > low if low_open else x >= low) and x <= high
    if not ok:
        raise ValueError(f"{name} = {value!r} is outside its valid range {valid}")
    return x


def _sensor_noise(value: Any, n: int) -> np.ndarray:
    """``sensor_noise`` as a (1,) or (n,) float array of finite standard deviations >= 0."""
    bad = ValueError(f"sensor_noise = {value!r} must be a standard deviation in "
                     f"[0, {S.OBS_BOUND:g}] (normalised units: at most the observation's bound; "
                     f"a number) or {n} of them (one per observation channel 0-{n - 1})")
    if isinstance(value, (str, bytes, bool, np.bool_, Mapping)) or value is None:
        raise bad
    try:
        noise = np.asarray(value)
    except (TypeError, ValueError):
        raise bad from None
    if noise.dtype.kind not in "iuf" or noise.ndim > 1:
        raise bad
    noise = noise.astype(np.float64)
    if noise.shape not in ((), (n,)) or not np.all(np.isfinite(noise)) or np.any(noise < 0) \
            or np.any(noise > S.OBS_BOUND):
        raise bad
    return noise


def coerce_actions(actions: Any, shape: tuple[int, ...], name: str = "action") -> np.ndarray:
    """``actions`` as a C-contiguous float64 array of exactly ``shape``, or ValueError naming
    ``name``, the shape and dtype given and the expected ones: real numbers only (integers and
    floats of any width; not bool, complex, strings or objects), no reshaping of another shape
    (a (2, 3) batch is not three actions of 2). Values outside the action space are left to the
    environment (it clips them, as documented); non-finite ones it refuses."""
    want = f"shape {shape} of real numbers (the action space: Box(-1, 1, {shape[-1:]}, float32))"
    try:
        a = np.asarray(actions)
    except (TypeError, ValueError):  # ragged nesting
        raise ValueError(f"{name} must be an array of {want}; got {actions!r}") from None
    if a.dtype.kind not in "iuf":
        what = {"b": "bool", "c": "complex", "U": "strings", "S": "bytes", "O": "objects"}.get(
            a.dtype.kind, str(a.dtype))
        raise ValueError(f"{name} must be an array of {want}; got {what} (dtype {a.dtype}) of "
                         f"shape {a.shape}")
    if a.shape != shape:
        raise ValueError(f"{name} must be an array of {want}; got shape {a.shape} "
                         f"(dtype {a.dtype})")
    return np.ascontiguousarray(a, dtype=np.float64)


def _spec(name: str, value: Any) -> Any:
    """A value or (low, high) range argument, in the domain's form."""
    if isinstance(value, list):
        value = tuple(value)
    if isinstance(value, tuple):
        if len(value) != 2:
            raise ValueError(f"{name} = {value!r} must be a number or a (low, high) range")
        lo = _number(f"{name}[0]", value[0], low=0.0, low_open=True)
        hi = _number(f"{name}[1]", value[1], low=0.0, low_open=True)
        if lo > hi:
            raise ValueError(f"{name} = {value!r}: low must not exceed high")
        return (lo, hi)
    # (a drop: the reward is normalised by v^2 / (2 Y), zero without one)
    return _number(name, value, low=0.0, low_open=True)


def _same(value: Any, default: Any) -> bool:
    """``value`` is the default (equal and of the same type: 0 is not False)."""
    if value is default:
        return True
    if isinstance(value, np.ndarray) or type(value) is not type(default):
        return False
    return bool(value == default)


class _ConfigBase:
    """What the landers' configurations share: the checks of the arguments both take (action
    mode, the domain's overrides, damping range, step timing, actuators, episode limit) and the
    arguments' API (``arguments``, ``kwargs``, ``replace``, ``resolve``, ``time_limit_s``,
    ``observation_space``, the repr)."""

    #: The constructor's arguments, in order, and their defaults (set below each class).
    _defaults: ClassVar[dict[str, Any]]
    #: The error of ``resolve`` given a ``config`` of another type (``{config!r}``: the value).
    _not_a_config: ClassVar[str]
    _arguments: dict[str, Any]
    max_episode_steps: int | None
    ctrl_dt: float
    obs_low: np.ndarray
    obs_high: np.ndarray

    # ------------------------------------------------------------- the shared checks --
    def _set_action_mode(self, action_mode: Any) -> None:
        if not isinstance(action_mode, str) or action_mode not in S.ACTION_MODES:
            raise ValueError(
                f"action_mode = {action_mode!r} is not one of {', '.join(S.ACTION_MODES)}"
            )
        self.action_mode = action_mode
        self.mode_code = S.ACTION_MODES[action_mode]

    @staticmethod
    def _domain_overrides(spring: Any, damped: Any, drop_height: Any,
                          touchdown_velocity: Any) -> dict[str, Any]:
        """The domain entries the environment's ``spring``, ``damped``, ``drop_height`` and
        ``touchdown_velocity`` arguments set."""
        overrides: dict[str, Any] = {}
        if spring is not None:
            if not isinstance(spring, str) or spring not in SPRING_MODELS:
                raise ValueError(f"spring = {spring!r} is not one of {', '.join(SPRING_MODELS)}")
            overrides["spring_model"] = spring
        if damped is not None:
            if not isinstance(damped, (bool, np.bool_)):
                raise ValueError(f"damped = {damped!r} must be True or False")
            overrides["damped"] = bool(damped)
        if drop_height is not None and touchdown_velocity is not None:
            raise ValueError("drop_height and touchdown_velocity are exclusive; give one of them")
        if drop_height is not None:
            overrides["drop_height_m"] = _spec("drop_height", drop_height)
        if touchdown_velocity is not None:
            overrides["touchdown_velocity_m_s"] = _spec("touchdown_velocity", touchdown_velocity)
        return overrides

    def _set_timing(self, c_min: Any, c_max: Any, sim_dt: Any, ctrl_dt: Any) -> None:
        """The damping range and the step's timing (``n_substeps`` sim steps per control step)."""
        self.c_min = _number("c_min", c_min, low=0.0)
        if self.c_min >= MAX_DAMPING_NMS_PER_RAD:
            raise ValueError(f"c_min = {c_min!r} is outside its valid range "
                             f"[0, {MAX_DAMPING_NMS_PER_RAD:g}) N m s/rad")
        self.c_max = _number("c_max", c_max, low=self.c_min, low_open=True,
                             high=MAX_DAMPING_NMS_PER_RAD)
        self.sim_dt = _number("sim_dt", sim_dt, low=0.0, low_open=True, high=MAX_SIM_DT)
        self.ctrl_dt = _number("ctrl_dt", ctrl_dt, low=0.0, low_open=True, high=1.0)
        n_sub = round(self.ctrl_dt / self.sim_dt)
        if n_sub > MAX_SUBSTEPS_PER_STEP:
            raise ValueError(
                f"ctrl_dt = {ctrl_dt!r} s at sim_dt = {sim_dt!r} s is {n_sub:.6g} substeps per "
                f"control step, above the {MAX_SUBSTEPS_PER_STEP} a step may take; valid range "
                f"of sim_dt [{self.ctrl_dt / MAX_SUBSTEPS_PER_STEP:.6g}, {MAX_SIM_DT:g}] s at "
                "this ctrl_dt"
            )
        if n_sub < 1 or abs(n_sub * self.sim_dt - self.ctrl_dt) > 1e-9 * self.ctrl_dt:
            raise ValueError(
                f"ctrl_dt = {ctrl_dt!r} must be a whole multiple (at least 1) of "
                f"sim_dt = {sim_dt!r}"
            )
        self.n_substeps = int(n_sub)

    def _set_actuators(self, damper_time_constant: Any, ratchet_delay: Any) -> None:
        """The damper's lag and the pawl's delay, and both in control steps: the lag's exact
        decay over a step and its mean, the delay rounded up to whole steps (after
        :meth:`_set_timing`)."""
        self.damper_time_constant = _number("damper_time_constant", damper_time_constant,
                                            low=0.0, high=MAX_ACTUATOR_DELAY_S)
        self.ratchet_delay = _number("ratchet_delay", ratchet_delay, low=0.0,
                                     high=MAX_ACTUATOR_DELAY_S)
        tau, dt = self.damper_time_constant, self.ctrl_dt
        self.lag_decay = math.exp(-dt / tau) if tau > 0.0 else 0.0
        self.lag_mean = tau / dt * -math.expm1(-dt / tau) if tau > 0.0 else 0.0
        self.ratchet_delay_steps = math.ceil(self.ratchet_delay / dt - 1e-9)

    @staticmethod
    def _episode_steps(max_episode_steps: Any) -> int | None:
        if max_episode_steps is not None:
            if isinstance(max_episode_steps, (bool, np.bool_)) or not isinstance(
                max_episode_steps, (int, np.integer)
            ) or max_episode_steps < 1:
                raise ValueError(
                    f"max_episode_steps = {max_episode_steps!r} must be a positive integer or None"
                )
            max_episode_steps = int(max_episode_steps)
        return max_episode_steps

    # -------------------------------------------------------------- the arguments --
    @property
    def arguments(self) -> dict[str, Any]:
        """Every constructor argument, as given (defaults included); a copy."""
        return dict(self._arguments)

    @property
    def kwargs(self) -> dict[str, Any]:
        """The constructor arguments that differ from their defaults: ``type(self)(**kwargs)``
        is this configuration."""
        defaults = self._defaults
        return {k: v for k, v in self._arguments.items() if not _same(v, defaults[k])}

    def replace(self, **changes: Any) -> Any:
        """A new configuration: this one with ``changes`` (constructor arguments) applied."""
        unknown = [k for k in changes if k not in self._defaults]
        if unknown:
            raise ValueError(f"unknown environment argument(s) {', '.join(map(repr, unknown))}; "
                             f"valid: {', '.join(self._defaults)}")
        return type(self)(**{**self._arguments, **changes})

    @classmethod
    def _resolve(cls, config: Any, keywords: dict[str, Any]) -> Any:
        if config is None:
            return cls(**keywords)
        if not isinstance(config, cls):
            raise ValueError(cls._not_a_config.format(config=config))
        given = [k for k, v in keywords.items() if not _same(v, cls._defaults[k])]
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
        return f"{type(self).__name__}({', '.join(f'{k}={v!r}' for k, v in self.kwargs.items())})"

    def observation_space(self) -> spaces.Box:
        return spaces.Box(self.obs_low.copy(), self.obs_high.copy(), dtype=np.float32)


class EnvConfig(_ConfigBase):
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

    _not_a_config = "config must be an EnvConfig or None; got {config!r}"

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
        damper_time_constant: float = 0.0,
        ratchet_delay: float = 0.0,
    ):
        self._arguments: dict[str, Any] = {
            name: value for name, value in locals().items() if name in _ARGUMENT_NAMES
        }
        self._set_action_mode(action_mode)
        overrides = self._domain_overrides(spring, damped, drop_height, touchdown_velocity)
        if params is not None and not isinstance(params, LanderParams):
            raise ValueError(f"params must be a LanderParams or None; got {params!r}")
        self.domain = Domain(domain, params, overrides, where="domain")

        self._set_timing(c_min, c_max, sim_dt, ctrl_dt)
        # (a weight is a penalty: negative ones would reward crashes and bottoming out)
        self.weights = {
            "w_peak": _number("w_peak", w_peak, low=0.0, high=MAX_WEIGHT),
            "w_rebound": _number("w_rebound", w_rebound, low=0.0, high=MAX_WEIGHT),
            "w_bottom": _number("w_bottom", w_bottom, low=0.0, high=MAX_WEIGHT),
            "w_crash": _number("w_crash", w_crash, low=0.0, high=MAX_WEIGHT),
        }
        if not isinstance(observe_params, (bool, np.bool_)):
            raise ValueError(f"observe_params must be True or False; got {observe_params!r}")
        self.observe_params = bool(observe_params)
        layout = lander_observation_layout(self.c_max, self.observe_params)
        self.observation_layout: ObservationLayout = layout
        noise = _sensor_noise(sensor_noise, S.N_BASE_OBS)
        if noise.ndim == 0:  # the continuous sensors
            noise = np.array([float(noise) if ch.sensor else 0.0
                              for ch in layout.channels[: S.N_BASE_OBS]])
        self.sensor_noise: np.ndarray | None = noise if np.any(noise > 0) else None
        self.settle_time = _number("settle_time", settle_time, low=0.0, high=MAX_SETTLE_TIME_S)
        self.settle_energy_fraction = _number(
            "settle_energy_fraction", settle_energy_fraction, low=0.0, high=1.0
        )
        # (below the undeformed ground a foot is always pressed in: a negative clearance would
        # ask for a foot that never rests)
        self.settle_clearance = _number("settle_clearance", settle_clearance, low=0.0,
                                        high=MAX_SETTLE_CLEARANCE_M)
        self.max_episode_steps = self._episode_steps(max_episode_steps)
        self.settle_steps = max(1, math.ceil(self.settle_time / self.ctrl_dt - 1e-9))
        # the actuators as they are (off by default here, so that the numbers stay; on by
        # default in the planar environment, whose docstring gives the values and sources)
        self._set_actuators(damper_time_constant, ratchet_delay)
        # last, once every argument is known good: the step must keep the integrator stable on
        # every lander the domain can give (its fixed parameters and each end of its ranges,
        # drums synthesised; a reset to other parameters is checked when it comes)
        for where, p in self.domain.corners():
            try:
                check_sim_dt(p, self.sim_dt)
            except ValueError as exc:
                raise ValueError(f"{exc} ({where})" if where else str(exc)) from None

        self.obs_dim = layout.dim
        if self.obs_dim != S.N_BASE_OBS + (S.N_PARAM_OBS if self.observe_params else 0):
            raise RuntimeError(f"the observation layout has {self.obs_dim} channels, the step "
                               f"writes {S.N_BASE_OBS} (+ {S.N_PARAM_OBS} parameters)")
        self.obs_low = layout.low
        self.obs_high = layout.high
        self._row_of = ParamsCache(self._compute_row)  # a repeated parameter set: one copy
        self._warned_energy = False

    # -------------------------------------------------------------- the arguments --
    def replace(self, **changes: Any) -> EnvConfig:
        """A new configuration: this one with ``changes`` (constructor arguments) applied."""
        config: EnvConfig = super().replace(**changes)
        return config

    @classmethod
    def resolve(cls, config: EnvConfig | None, **keywords: Any) -> EnvConfig:
        """The configuration of an environment built with ``config=`` or with keywords: the
        given ``config`` (every keyword must then be at its default: one or the other, not
        both), else ``EnvConfig(**keywords)``."""
        resolved: EnvConfig = cls._resolve(config, keywords)
        return resolved

    # ------------------------------------------------------------------------- spaces --
    def action_space(self) -> spaces.Box:
        return spaces.Box(-1.0, 1.0, (2,), np.float32)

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
        f[S.EnvRow.C_STATE] = self.c_min
        f[S.EnvRow.LAG_MEAN] = self.lag_mean
        f[S.EnvRow.LAG_DECAY] = self.lag_decay
        f[S.EnvRow.DELAY_STEPS] = self.ratchet_delay_steps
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
        ``settled``, ``is_success`` (neither bottomed out nor crashed), ``friction_locked``
        (:data:`FRICTION_LOCK_DEFLECTION`) and ``episode_return`` (minus the weighted metrics:
        what the rewards of the episode add up to). A metric that is undefined in the episode
        (NaN in DropMetrics) is :data:`NEVER` (inf): the info never holds NaN. Computed by the
        vector environment's compiled pass on lander ``i`` alone, so the single and the vector
        environment give the same numbers.
        """
        floats, flags = self._info_buffers(batch, f, np.array([i], dtype=np.intp))
        rows = [float(x) for x in floats[:, i]] + [bool(x) for x in flags[:, i]]
        return {key: rows[r] for key, r in zip(INFO_KEYS, _INFO_ROW, strict=True)}

    def vector_episode_infos(
        self, batch: LanderBatch, f: np.ndarray, indices: np.ndarray
    ) -> dict[str, np.ndarray]:
        """:meth:`episode_info` of the landers ``indices`` as vector infos: every key an array
        over the whole batch with its ``_key`` mask (True at ``indices``), in the layout
        Gymnasium's ``VectorEnv._add_info`` gives, computed in one compiled pass instead of per
        lander and key (the keys of one dtype share one buffer)."""
        n = batch.n
        idx = np.asarray(indices, dtype=np.intp)
        floats, flags = self._info_buffers(batch, f, idx)
        masks = np.zeros((len(INFO_KEYS), n), dtype=np.bool_)
        masks[:, idx] = True
        rows = list(floats) + list(flags)  # in _FLOAT_INFO + _BOOL_INFO order
        values = [rows[r] for r in _INFO_ROW]
        pairs = [x for pair in zip(values, list(masks), strict=True) for x in pair]
        return dict(zip(_INFO_ORDER, pairs, strict=True))

    def _info_buffers(self, batch: LanderBatch, f: np.ndarray,
                      idx: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The float and flag rows of the infos of landers ``idx`` (columns of the batch)."""
        n = batch.n
        floats = np.zeros((len(_FLOAT_INFO), n))
        flags = np.zeros((len(_BOOL_INFO), n), dtype=np.bool_)
        S.episode_infos(idx, batch.state, batch.acc, batch.param_rows, batch.tables.array,
                        batch.damping, batch.sim_dt, f, batch.state0, batch.drop_constants,
                        batch.energy0, _FLOAT_METRIC_COLS, _BOOL_METRIC_COLS, NEVER,
                        FRICTION_LOCK_DEFLECTION, floats, flags)
        if not self._warned_energy:
            err = floats[_ENERGY_ERROR_ROW, idx]
            bad = np.flatnonzero(~(err <= ENERGY_TOLERANCE * np.abs(
                floats[_ENERGY_INITIAL_ROW, idx])))
            if bad.size:
                self._warned_energy = True
                i = int(idx[bad[0]])
                logger.warn(
                    f"the energy balance of an episode is off by {err[bad[0]]:.4g} J, beyond "
                    f"{ENERGY_TOLERANCE:g} of its initial energy "
                    f"{floats[_ENERGY_INITIAL_ROW, i]:.4g} J: the step sim_dt = "
                    f"{self.sim_dt:g} s does not resolve it (parameters "
                    f"{batch.params[i].to_dict()}); its metrics are not to be trusted "
                    "(warned once per configuration)")
        return floats, flags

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
EnvConfig._defaults = _DEFAULTS
