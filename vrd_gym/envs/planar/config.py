"""The validated settings of the planar environments: :class:`PlanarEnvConfig`.

The sibling of :class:`vrd_gym.envs.EnvConfig` with its conventions: every constructor argument
checked (a bad one raises one line of ValueError naming it, its value and its valid range),
``kwargs``, ``replace``, ``resolve`` (``config=`` or the keywords, not both), the spaces, the
observation layout, and the per-lander row of the compiled step for an episode's parameters.
"""

from __future__ import annotations

import inspect
import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from gymnasium import logger, spaces

from ...params_planar import PlanarLanderParams
from ...physics.planar_metrics import BOOL_METRICS, CONST, METRIC_NAMES, SETTLE_HOLD_S
from ...simulation import ENERGY_TOLERANCE, check_sim_dt
from ...simulation_planar import DEFAULT_PLANAR_SIM_DT, PlanarLanderBatch
from .._config import (
    DEFAULT_C_MAX,
    DEFAULT_C_MIN,
    DEFAULT_CTRL_DT,
    MAX_WEIGHT,
    NEVER,
    _ConfigBase,
    _number,
    _sensor_noise,
)
from ..domain import DomainSpec
from . import _step as S
from .domain import PlanarDomain
from .observation import N_BASE_OBS, OBS_BOUND, PARAM_CHANNELS, planar_observation_layout

__all__ = [
    "DEFAULT_DAMPER_TIME_CONSTANT_S",
    "DEFAULT_DEPARTURE_HEIGHT_M",
    "DEFAULT_PLANAR_MAX_EPISODE_STEPS",
    "DEFAULT_PLANAR_SENSOR_NOISE",
    "DEFAULT_PLANAR_WEIGHTS",
    "DEFAULT_RATCHET_DELAY_S",
    "PLANAR_INFO_KEYS",
    "PlanarEnvConfig",
]

#: The damper's first-order time constant [s] by default: a magnetorheological damper's force
#: follows its command with a time constant of a few ms to tens of ms (Spencer, Dyke, Sain &
#: Carlson 1997, J. Eng. Mech. 123(3): a first-order filter of 190 1/s, 5 ms, on the command;
#: Koo, Goncalves & Ahmadian 2006, Smart Mater. Struct. 15: response times of 10-30 ms with a
#: voltage driver). 10 ms: the middle of that range.
DEFAULT_DAMPER_TIME_CONSTANT_S = 0.01
#: The ratchet pawl's engagement delay [s] by default: the response of a small push-pull
#: solenoid that drops the pawl (a few ms to 20 ms in manufacturers' data sheets); the pawl
#: lifts at once (its spring). 5 ms.
DEFAULT_RATCHET_DELAY_S = 0.005
#: Departure: the lander, after the inversion point with every foot off the ground and moving
#: away from it, would rise this far above its touchdown height on its ballistic flight [m]
#: (four leg lengths; a passive landing on Earth rebounds about 0.1 m).
DEFAULT_DEPARTURE_HEIGHT_M = 1.0
#: Sensor noise by default (standard deviation, normalised units) on the nine continuous
#: sensors: 1 m/s^2 on the accelerometer, 0.05 rad/s on the gyro, 0.3 deg of pitch, 2.5 mm of
#: altitude, 1 % of the stroke angle and 0.5 rad/s on the legs' encoders (MEMS-IMU class).
DEFAULT_PLANAR_SENSOR_NOISE = 0.01
#: Reward weights by default (see VRDPlanarLanderEnv's Rewards).
DEFAULT_PLANAR_WEIGHTS = {"w_peak": 1.0, "w_rebound": 1.0, "w_bottom": 1.0, "w_slide": 1.0,
                          "w_fail": 100.0}
DEFAULT_PLANAR_MAX_EPISODE_STEPS = 1500
#: The largest damper time constant and ratchet delay [s].
MAX_ACTUATOR_DELAY_S = 1.0

_PARAM_NAMES = tuple(name for name, *_ in PARAM_CHANNELS)
_SIGNED = {"slope_deg", "touchdown_horizontal_velocity_m_s"}

#: The keys of an episode's info: PlanarMetrics' fields and the environment's own.
PLANAR_INFO_KEYS: tuple[str, ...] = METRIC_NAMES + (
    "rebound_over_stroke", "slide_over_leg_length", "departed", "failed", "is_success",
    "episode_return",
)


def _param_value(p: PlanarLanderParams, name: str) -> float:
    if hasattr(p.leg, name):
        return float(getattr(p.leg, name))
    return float(getattr(p, name))


class PlanarEnvConfig(_ConfigBase):
    """Every setting of a planar lander environment, validated (the arguments of
    :class:`~vrd_gym.envs.planar.VRDPlanarLanderEnv` but ``render_mode``).

    ```python
    >>> from vrd_gym.envs.planar import PlanarEnvConfig
    >>> cfg = PlanarEnvConfig(domain="slopes", w_fail=50.0)
    >>> cfg.replace(spring="linear")
    PlanarEnvConfig(spring='linear', domain='slopes', w_fail=50.0)

    ```
    """

    _not_a_config = "config = {config!r} must be a PlanarEnvConfig or None"

    def __init__(
        self,
        *,
        action_mode: str = "damping+ratchet",
        spring: str | None = None,
        damped: bool | None = None,
        domain: DomainSpec = "nominal",
        drop_height: float | tuple[float, float] | None = None,
        touchdown_velocity: float | tuple[float, float] | None = None,
        params: PlanarLanderParams | None = None,
        c_min: float = DEFAULT_C_MIN,
        c_max: float = DEFAULT_C_MAX,
        ctrl_dt: float = DEFAULT_CTRL_DT,
        sim_dt: float = DEFAULT_PLANAR_SIM_DT,
        damper_time_constant: float = DEFAULT_DAMPER_TIME_CONSTANT_S,
        ratchet_delay: float = DEFAULT_RATCHET_DELAY_S,
        w_peak: float = DEFAULT_PLANAR_WEIGHTS["w_peak"],
        w_rebound: float = DEFAULT_PLANAR_WEIGHTS["w_rebound"],
        w_bottom: float = DEFAULT_PLANAR_WEIGHTS["w_bottom"],
        w_slide: float = DEFAULT_PLANAR_WEIGHTS["w_slide"],
        w_fail: float = DEFAULT_PLANAR_WEIGHTS["w_fail"],
        observe_params: bool = False,
        sensor_noise: float | Sequence[float] = DEFAULT_PLANAR_SENSOR_NOISE,
        departure_height: float = DEFAULT_DEPARTURE_HEIGHT_M,
        max_episode_steps: int | None = DEFAULT_PLANAR_MAX_EPISODE_STEPS,
    ):
        self._arguments: dict[str, Any] = {
            name: value for name, value in locals().items() if name in _ARGUMENT_NAMES
        }
        self._set_action_mode(action_mode)
        overrides = self._domain_overrides(spring, damped, drop_height, touchdown_velocity)
        if params is not None and not isinstance(params, PlanarLanderParams):
            raise ValueError(f"params = {params!r} must be a PlanarLanderParams or None")
        self.domain = PlanarDomain(domain, params, overrides, where="domain")

        self._set_timing(c_min, c_max, sim_dt, ctrl_dt)
        self._set_actuators(damper_time_constant, ratchet_delay)
        self.weights = {
            name: _number(name, value, low=0.0, high=MAX_WEIGHT)
            for name, value in (("w_peak", w_peak), ("w_rebound", w_rebound),
                                ("w_bottom", w_bottom), ("w_slide", w_slide),
                                ("w_fail", w_fail))
        }
        if not isinstance(observe_params, (bool, np.bool_)):
            raise ValueError(f"observe_params = {observe_params!r} must be True or False")
        self.observe_params = bool(observe_params)
        layout = planar_observation_layout(self.c_max, self.observe_params)
        self.observation_layout = layout
        noise = _sensor_noise(sensor_noise, N_BASE_OBS)
        if noise.ndim == 0:
            noise = np.array([float(noise) if ch.sensor else 0.0
                              for ch in layout.channels[:N_BASE_OBS]])
        self.sensor_noise: np.ndarray | None = noise if np.any(noise > 0) else None
        self.departure_height = _number("departure_height", departure_height, low=0.0,
                                        low_open=True, high=1e6)
        self.max_episode_steps = self._episode_steps(max_episode_steps)
        # the step must resolve every lander the domain gives (the leg's stiffest vibration,
        # the one-third lander's criterion) and each corner must have a touchdown
        for where, p in self.domain.corners():
            try:
                check_sim_dt(p.leg, self.sim_dt)
                PlanarLanderBatch([p], self.sim_dt)
            except ValueError as exc:
                raise ValueError(f"{exc} ({where})" if where else str(exc)) from None
        self.obs_dim = layout.dim
        self.obs_low = layout.low
        self.obs_high = layout.high
        self._warned_energy = False

    # -------------------------------------------------------------- the arguments --
    def replace(self, **changes: Any) -> PlanarEnvConfig:
        """A new configuration: this one with ``changes`` applied."""
        config: PlanarEnvConfig = super().replace(**changes)
        return config

    @classmethod
    def resolve(cls, config: PlanarEnvConfig | None, **keywords: Any) -> PlanarEnvConfig:
        """``config`` (every keyword then at its default), else ``PlanarEnvConfig(**keywords)``."""
        resolved: PlanarEnvConfig = cls._resolve(config, keywords)
        return resolved

    # ------------------------------------------------------------------------- spaces --
    def action_space(self) -> spaces.Box:
        return spaces.Box(-1.0, 1.0, (4,), np.float32)

    # ---------------------------------------------------------------------- episodes --
    def fill_row(self, f: np.ndarray, p: PlanarLanderParams, constants: np.ndarray) -> None:
        """Set lander row ``f`` (length ``N_F``) for a new episode with parameters ``p`` whose
        landing constants (``planar_metrics.landing_constants``) are ``constants``."""
        R = S.PlanarRow
        f[:] = 0.0
        f[R.CMIN] = self.c_min
        f[R.CMAX] = self.c_max
        f[R.CPASSIVE] = p.leg.effective_hinge_damping
        f[R.MODE] = self.mode_code
        f[R.NSUB] = self.n_substeps
        f[R.SIMDT] = self.sim_dt
        f[R.CTRLDT] = self.ctrl_dt
        f[R.LAG_MEAN] = self.lag_mean
        f[R.LAG_DECAY] = self.lag_decay
        f[R.DELAY_STEPS] = self.ratchet_delay_steps
        f[R.C1_STATE] = f[R.C23_STATE] = self.c_min
        f[R.C1_NOW] = f[R.C23_NOW] = self.c_min
        f[R.G] = p.leg.gravity_m_s2
        f[R.SA] = math.sin(p.slope_rad)
        f[R.CA] = math.cos(p.slope_rad)
        f[R.H] = p.chassis_com_height_m
        f[R.S] = p.leg.leg_length_m
        f[R.PHI_END] = p.leg.stroke_angle_rad
        f[R.STROKE] = p.leg.available_stroke_m
        f[R.BEST] = constants[CONST.BEST_POSSIBLE]
        f[R.N_TD] = constants[CONST.N_TOUCHDOWN]
        f[R.T_TD] = constants[CONST.T_TOUCHDOWN]
        f[R.DEPART_H] = self.departure_height
        f[R.SETTLE_HOLD] = SETTLE_HOLD_S
        for name in ("w_peak", "w_rebound", "w_bottom", "w_slide", "w_fail"):
            f[{"w_peak": R.WPEAK, "w_rebound": R.WREB, "w_bottom": R.WBOT, "w_slide": R.WSLIDE,
               "w_fail": R.WFAIL}[name]] = self.weights[name]
        f[R.MAX_STEPS] = self.max_episode_steps or 0
        if self.observe_params:
            for k, (name, scale, _unit, _what) in enumerate(PARAM_CHANNELS):
                low = -OBS_BOUND if name in _SIGNED else 0.0
                f[R.XPARAM + k] = min(max(_param_value(p, name) / scale, low), OBS_BOUND)

    def add_noise(self, obs: np.ndarray, rng: np.random.Generator) -> None:
        """Add the sensor noise to one observation in place (then saturate it at the bounds)."""
        noise = self.sensor_noise
        if noise is None:
            return
        draw = noise * rng.standard_normal(N_BASE_OBS)
        base = obs[:N_BASE_OBS]
        base += draw.astype(np.float32)
        np.clip(base, self.obs_low[:N_BASE_OBS], self.obs_high[:N_BASE_OBS], out=base)

    def episode_info(self, batch: PlanarLanderBatch, f: np.ndarray, i: int) -> dict[str, Any]:
        """Every metric of lander ``i``'s episode (PlanarMetrics' names; undefined ones, NaN
        there, are :data:`~vrd_gym.envs._config.NEVER`, inf) and the environment's own keys:
        ``rebound_over_stroke``, ``slide_over_leg_length`` (|slide_distance| / leg length),
        ``departed``, ``failed`` (tipped over, crashed or departed), ``is_success`` (none of
        those and no bottom-out) and ``episode_return`` (minus the weighted metrics)."""
        row = batch.metrics_array([i])[0]
        p = batch.params[i]
        info: dict[str, Any] = {}
        for name, x in zip(METRIC_NAMES, row.tolist(), strict=True):
            info[name] = bool(x) if name in BOOL_METRICS else (x if x == x else NEVER)
        info["rebound_over_stroke"] = info["rebound_height"] / p.leg.available_stroke_m
        info["slide_over_leg_length"] = abs(info["slide_distance"]) / p.leg.leg_length_m
        departed = bool(f[i, S.PlanarRow.DEPARTED] != 0.0)
        info["departed"] = departed
        failed = bool(info["tipped_over"] or info["crashed"] or departed)
        info["failed"] = failed
        info["is_success"] = not (failed or info["bottomed_out"])
        info["episode_return"] = -self.weighted_metrics(info)
        if not self._warned_energy and not (
                info["energy_balance_error"] <= ENERGY_TOLERANCE * abs(info["energy_initial"])):
            self._warned_energy = True
            logger.warn(
                f"the energy balance of an episode is off by {info['energy_balance_error']:.4g} "
                f"J, beyond {ENERGY_TOLERANCE:g} of its initial energy "
                f"{info['energy_initial']:.4g} J at sim_dt = {self.sim_dt:g} s (parameters "
                f"{p.to_dict()}); its metrics are not to be trusted (warned once per "
                "configuration)")
        return info

    def weighted_metrics(self, info: Mapping[str, Any]) -> float:
        """w_peak peak_over_best + w_rebound rebound_over_stroke + w_bottom bottomed_out
        + w_slide slide_over_leg_length + w_fail failed: minus the episode's return."""
        w = self.weights
        return float(S.penalty.py_func(
            w["w_peak"], w["w_rebound"], w["w_bottom"], w["w_slide"], w["w_fail"],
            float(info["peak_over_best"]), float(info["rebound_over_stroke"]),
            float(info["bottomed_out"]), float(info["slide_over_leg_length"]),
            float(info["failed"])))


_DEFAULTS: dict[str, Any] = {
    name: p.default for name, p in inspect.signature(PlanarEnvConfig.__init__).parameters.items()
    if name != "self"
}
_ARGUMENT_NAMES: tuple[str, ...] = tuple(_DEFAULTS)
PlanarEnvConfig._defaults = _DEFAULTS
