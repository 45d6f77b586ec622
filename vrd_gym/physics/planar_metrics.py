"""The landing metrics of the planar lander from the kernel's accumulators
(docs/planar_model.md §7).

The first core's metrics (docs/model.md §7) are kept under their names, read for a landing on a
slope along the ground's normal n (on flat ground n is the vertical and they are the first
core's): the payload is the chassis' centre of mass C, its deceleration ``n . C''``, Y_d its travel
along n from touchdown to the inversion point (the first instant ``n . C'`` >= 0), E_d the normal
ground force's work along that travel, the theoretical best (Eq 30) ``v_n^2 / (2 Y_d)`` with
``v_n`` the touchdown normal speed. Energies are the whole lander's (the one-third model's are one
leg's share: a third, less the chassis' potential m g h above the hinges). Added: the payload's
peak acceleration magnitude, the attitude (largest |pitch| and |pitch rate|, the final pitch),
the slide along the slope, tip-over, the smallest stability margin, the settle time, and every
leg's bottom-out.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields
from enum import IntEnum
from typing import Any

import numpy as np

from ..params_planar import PlanarLanderParams
from . import planar_kernel as PK
from .layout import layout_of

__all__ = [
    "BOOL_METRICS",
    "CONST",
    "METRIC",
    "METRIC_NAMES",
    "SETTLE_HOLD_S",
    "PlanarMetrics",
    "landing_constants",
    "metrics_array",
    "metrics_from_row",
]

#: A lander counts as settled when it has stayed below the settle speed and pitch rate this long.
SETTLE_HOLD_S = 0.1


@dataclass(frozen=True)
class PlanarMetrics:
    """Every metric of one planar landing (SI units; times from release unless noted)."""

    # --- the first core's, along the ground's normal -------------------------------------------
    touchdown_time: float  # release to the first foot contact [s]
    touchdown_velocity: float  # the payload's normal speed towards the ground at touchdown [m/s]
    inverted: bool  # the payload stopped moving towards the ground within the run
    inversion_time: float  # its standstill (inversion point), from release [s]
    deceleration_time: float  # touchdown to inversion [s]
    Y_d: float  # the payload's normal travel from touchdown to the inversion point [m]
    D: float  # effective drop H + Y_d [m]
    E_d: float  # Eq 28: normal ground force times the payload's normal travel, to inversion [J]
    theoretical_best: float  # Eq 30: v_n^2 / (2 Y_d) [m/s^2]
    best_possible_deceleration: float  # v_n^2 / (2 Y_available): depends on the touchdown only
    peak_deceleration: float  # max n . C'' over the run [m/s^2]
    peak_deceleration_stroke: float  # max n . C'' from touchdown to the inversion point
    peak_specific_force: float  # max n . (C'' - g) (the payload's accelerometer, normal axis)
    peak_over_best: float  # peak_deceleration / best_possible_deceleration
    eta_E_eff: float  # theoretical_best / peak_deceleration_stroke
    eps_peak_vs_theoretical: float  # Eq 34 against the theoretical best
    eps_eta_vs_theoretical: float  # Eq 34 against eta = 1
    rebound_height: float  # max rise of the payload along n above its lowest point [m]
    lifted_off: bool  # a foot left the ground after the inversion point
    bottomed_out: bool  # a leg passed its full stroke (the end stop acted)
    bottom_out_time: float  # the first one, since touchdown, nan if never [s]
    crashed: bool  # a chassis corner reached the ground
    max_deflection: float  # max leg deflection of any leg [rad]
    peak_ground_force: float  # max normal force at one foot [N]
    dissipated_hinge: float  # [J], whole lander
    dissipated_ground: float
    dissipated_friction: float
    dissipated_end_stop: float
    dissipated_ratchet: float
    energy_initial: float  # at touchdown [J]
    energy_final: float  # kinetic + gravitational + elastic at the end [J]
    energy_balance_error: float  # |final + dissipated - initial| [J]
    duration: float  # simulated time after touchdown [s]
    # --- the planar lander's own ----------------------------------------------------------------
    touchdown_vertical_velocity: float  # the payload's, downwards positive [m/s]
    touchdown_horizontal_velocity: float  # the payload's, towards leg 1 positive [m/s]
    touchdown_pitch: float  # [rad]
    touchdown_pitch_rate: float  # [rad/s]
    peak_acceleration_magnitude: float  # max |C''| over the run [m/s^2]
    max_pitch: float  # max |pitch| over the run [rad]
    max_pitch_rate: float  # max |pitch rate| [rad/s]
    final_pitch: float  # [rad]
    slide_distance: float  # the lander's CoM along the slope, touchdown to end, downhill > 0 [m]
    tipped_over: bool  # on a foot, the CoM's vertical passed the downhill support, moving on (§7)
    tip_over_time: float  # since touchdown, nan if never [s]
    min_stability_margin: float  # smallest distance of the CoM's vertical inside the support [m]
    settled: bool  # at rest (below the settle speed and rate) for SETTLE_HOLD_S at the end
    settle_time: float  # since touchdown, the last time it moved; nan if not settled [s]
    crash_time: float  # since touchdown, nan if never [s]
    bottomed_out_leg1: bool
    bottomed_out_legs23: bool
    bottom_out_time_leg1: float  # since touchdown, nan if never [s]
    bottom_out_time_legs23: float
    max_deflection_leg1: float  # [rad]
    max_deflection_legs23: float
    dissipated_soil: float  # by the plastic soil's permanent dents [J]
    dissipated_body: float  # by the ground's damping at the chassis corners [J]
    landed: bool  # no tip-over, no crash, no bottom-out

    def to_dict(self) -> dict[str, float | bool]:
        return asdict(self)


#: The metrics in PlanarMetrics' field order (the columns of :func:`metrics_array`).
METRIC_NAMES: tuple[str, ...] = tuple(f.name for f in fields(PlanarMetrics))
#: Column of each metric, generated from the field order.
METRIC = layout_of("METRIC", [n.upper() for n in METRIC_NAMES])
BOOL_METRICS: frozenset[str] = frozenset(
    f.name for f in fields(PlanarMetrics) if f.type in ("bool", bool))
N_METRICS = len(METRIC_NAMES)

#: Per-lander constants of a landing that the metrics need (columns of landing_constants' rows).
CONST = IntEnum("CONST", """
    TOUCHDOWN_TIME TOUCHDOWN_NORMAL_SPEED VERTICAL_SPEED HORIZONTAL_VELOCITY PITCH PITCH_RATE
    BEST_POSSIBLE DROP_HEIGHT N_TOUCHDOWN T_TOUCHDOWN G_NORMAL
""", start=0)
N_CONST = len(CONST)


def landing_constants(params: PlanarLanderParams, state0: np.ndarray, row: np.ndarray,
                      time_from_release_s: float) -> np.ndarray:
    """The row of per-landing constants :func:`metrics_array` takes, from the exact touchdown
    state ``state0`` and the lander's parameter ``row``."""
    obs = np.empty((1, PK.N_OBS))
    PK.geometry_batch(state0[None, :], row[None, :], obs)
    sa, ca = math.sin(params.slope_rad), math.cos(params.slope_rad)
    h = params.chassis_com_height_m
    psi, vp = state0[PK.STATE.PITCH], state0[PK.STATE.VPITCH]
    vcx = state0[PK.STATE.VX] - h * vp * math.cos(psi)
    vcy = state0[PK.STATE.VY] - h * vp * math.sin(psi)
    v_n = -obs[0, PK.OBS.VN_C]
    c = np.zeros(N_CONST)
    c[CONST.TOUCHDOWN_TIME] = time_from_release_s
    c[CONST.TOUCHDOWN_NORMAL_SPEED] = v_n
    c[CONST.VERTICAL_SPEED] = -vcy
    c[CONST.HORIZONTAL_VELOCITY] = vcx
    c[CONST.PITCH] = psi
    c[CONST.PITCH_RATE] = vp
    c[CONST.BEST_POSSIBLE] = v_n * v_n / (2.0 * params.leg.available_stroke_m)
    c[CONST.DROP_HEIGHT] = params.leg.effective_drop_height_m
    c[CONST.N_TOUCHDOWN] = obs[0, PK.OBS.NC]
    c[CONST.T_TOUCHDOWN] = obs[0, PK.OBS.T_G]
    c[CONST.G_NORMAL] = params.leg.gravity_m_s2 * ca
    del sa
    return c


def metrics_array(acc: np.ndarray, constants: np.ndarray, energy0: np.ndarray,
                  energy_now: np.ndarray, plastic: np.ndarray, final: np.ndarray,
                  state: np.ndarray) -> np.ndarray:
    """(k, N_METRICS): every PlanarMetrics field of k landers, in field order (flags 0/1).

    ``acc`` (k, N_ACC), ``constants`` (k, N_CONST), ``energy0``, ``energy_now`` (kinetic +
    gravitational + elastic now) and ``plastic`` (the soil's dissipation) (k,) [J], ``final``
    (k, N_OBS) the observables of the final state (``planar_kernel.geometry_batch``),
    ``state`` (k, N_STATE).
    """
    a = np.asarray(acc, dtype=float)
    c = np.asarray(constants, dtype=float)
    k = a.shape[0]
    o = np.full((k, N_METRICS), np.nan)
    A, C, M = PK.ACC, CONST, METRIC
    with np.errstate(invalid="ignore", divide="ignore"):
        t_td = c[:, C.TOUCHDOWN_TIME]
        v = c[:, C.TOUCHDOWN_NORMAL_SPEED]
        best = c[:, C.BEST_POSSIBLE]
        inverted = a[:, A.INVERTED] != 0.0
        n_s = np.where(inverted, a[:, A.N_INV], a[:, A.N_MIN])  # the lowest point
        y_d = c[:, C.N_TOUCHDOWN] - n_s
        t_inv = np.where(inverted, a[:, A.T_INV], np.nan)
        theoretical = np.where(y_d > 0.0, v * v / (2.0 * y_d), np.nan)
        peak_stroke = a[:, A.PEAK_DEC_STROKE]
        eta = np.where(peak_stroke > 0.0, theoretical / peak_stroke, np.nan)
        peak = a[:, A.PEAK_DEC]
        dissipated = (a[:, A.W_HINGE] + a[:, A.W_GROUND] + a[:, A.W_FRICTION] + a[:, A.W_STOP]
                      + a[:, A.W_RATCHET] + a[:, A.W_BODY] + plastic)
        rebound = np.where(inverted, a[:, A.N_MAX_POST] - n_s, 0.0)
        bot1 = a[:, A.BOTTOMED1] != 0.0
        bot2 = a[:, A.BOTTOMED23] != 0.0
        t_b1 = np.where(bot1, a[:, A.T_BOTTOM1], np.nan)
        t_b2 = np.where(bot2, a[:, A.T_BOTTOM23], np.nan)
        crashed = a[:, A.CRASHED] != 0.0
        tipped = a[:, A.TIPPED] != 0.0
        duration = a[:, A.T]
        settled = duration - a[:, A.T_UNSETTLED] >= SETTLE_HOLD_S
        o[:, M.TOUCHDOWN_TIME] = t_td
        o[:, M.TOUCHDOWN_VELOCITY] = v
        o[:, M.INVERTED] = inverted
        o[:, M.INVERSION_TIME] = t_td + t_inv
        o[:, M.DECELERATION_TIME] = t_inv
        o[:, M.Y_D] = y_d
        o[:, M.D] = c[:, C.DROP_HEIGHT] + y_d
        o[:, M.E_D] = a[:, A.ED]
        o[:, M.THEORETICAL_BEST] = theoretical
        o[:, M.BEST_POSSIBLE_DECELERATION] = best
        o[:, M.PEAK_DECELERATION] = peak
        o[:, M.PEAK_DECELERATION_STROKE] = peak_stroke
        o[:, M.PEAK_SPECIFIC_FORCE] = peak + c[:, C.G_NORMAL]
        o[:, M.PEAK_OVER_BEST] = np.where(best > 0.0, peak / best, np.nan)
        o[:, M.ETA_E_EFF] = eta
        o[:, M.EPS_PEAK_VS_THEORETICAL] = np.where(
            theoretical > 0.0, (peak_stroke - theoretical) / theoretical, np.nan)
        o[:, M.EPS_ETA_VS_THEORETICAL] = eta - 1.0
        o[:, M.REBOUND_HEIGHT] = np.maximum(rebound, 0.0)
        o[:, M.LIFTED_OFF] = a[:, A.LIFTOFF] != 0.0
        o[:, M.BOTTOMED_OUT] = bot1 | bot2
        o[:, M.BOTTOM_OUT_TIME] = np.fmin(t_b1, t_b2)
        o[:, M.CRASHED] = crashed
        o[:, M.MAX_DEFLECTION] = np.maximum(a[:, A.PHI1_MAX], a[:, A.PHI23_MAX])
        o[:, M.PEAK_GROUND_FORCE] = a[:, A.PEAK_FN]
        o[:, M.DISSIPATED_HINGE] = a[:, A.W_HINGE]
        o[:, M.DISSIPATED_GROUND] = a[:, A.W_GROUND]
        o[:, M.DISSIPATED_FRICTION] = a[:, A.W_FRICTION]
        o[:, M.DISSIPATED_END_STOP] = a[:, A.W_STOP]
        o[:, M.DISSIPATED_RATCHET] = a[:, A.W_RATCHET]
        o[:, M.ENERGY_INITIAL] = energy0
        o[:, M.ENERGY_FINAL] = energy_now
        o[:, M.ENERGY_BALANCE_ERROR] = np.abs(energy_now + dissipated - energy0)
        o[:, M.DURATION] = duration
        o[:, M.TOUCHDOWN_VERTICAL_VELOCITY] = c[:, C.VERTICAL_SPEED]
        o[:, M.TOUCHDOWN_HORIZONTAL_VELOCITY] = c[:, C.HORIZONTAL_VELOCITY]
        o[:, M.TOUCHDOWN_PITCH] = c[:, C.PITCH]
        o[:, M.TOUCHDOWN_PITCH_RATE] = c[:, C.PITCH_RATE]
        o[:, M.PEAK_ACCELERATION_MAGNITUDE] = a[:, A.PEAK_ACC_MAG]
        o[:, M.MAX_PITCH] = a[:, A.PITCH_MAX]
        o[:, M.MAX_PITCH_RATE] = a[:, A.PITCH_RATE_MAX]
        o[:, M.FINAL_PITCH] = state[:, PK.STATE.PITCH]
        o[:, M.SLIDE_DISTANCE] = final[:, PK.OBS.T_G] - c[:, C.T_TOUCHDOWN]
        o[:, M.TIPPED_OVER] = tipped
        o[:, M.TIP_OVER_TIME] = np.where(tipped, a[:, A.T_TIP], np.nan)
        o[:, M.MIN_STABILITY_MARGIN] = a[:, A.MARGIN_MIN]
        o[:, M.SETTLED] = settled
        o[:, M.SETTLE_TIME] = np.where(settled, a[:, A.T_UNSETTLED], np.nan)
        o[:, M.CRASH_TIME] = np.where(crashed, a[:, A.T_CRASH], np.nan)
        o[:, M.BOTTOMED_OUT_LEG1] = bot1
        o[:, M.BOTTOMED_OUT_LEGS23] = bot2
        o[:, M.BOTTOM_OUT_TIME_LEG1] = t_b1
        o[:, M.BOTTOM_OUT_TIME_LEGS23] = t_b2
        o[:, M.MAX_DEFLECTION_LEG1] = a[:, A.PHI1_MAX]
        o[:, M.MAX_DEFLECTION_LEGS23] = a[:, A.PHI23_MAX]
        o[:, M.DISSIPATED_SOIL] = plastic
        o[:, M.DISSIPATED_BODY] = a[:, A.W_BODY]
        o[:, M.LANDED] = ~(tipped | crashed | bot1 | bot2)
    return o


def metrics_from_row(row: np.ndarray) -> PlanarMetrics:
    """:class:`PlanarMetrics` from one row of :func:`metrics_array`."""
    values: dict[str, Any] = {  # each field's float or bool
        name: bool(x) if name in BOOL_METRICS else float(x)
        for name, x in zip(METRIC_NAMES, row.tolist(), strict=True)
    }
    return PlanarMetrics(**values)
