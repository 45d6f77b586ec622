"""The compiled halves of the planar environments' control step, shared by the single and the
vector environment (which is what makes them bitwise identical).

A control step is three calls: :func:`apply_actions` maps every lander's action onto the
actuators (the damper's first-order lag and the ratchet pawl's engagement delay) and fills the
kernel's control rows; the planar kernel (``planar_kernel.step_batch``) integrates the substeps;
:func:`outcomes` computes each lander's observation, reward increment and episode flags. Every
per-lander constant and running quantity lives in one float64 row (columns :class:`PlanarRow`).
Each lander's numbers are computed by the same code whatever the batch holds.
"""

from __future__ import annotations

import math
from enum import auto

import numba as nb

from ...physics import planar_kernel as PK
from ...physics.jit import INLINE, cached_njit
from ...physics.layout import Layout
from . import observation as _observation
from .observation import (
    ACCEL_SCALE_M_S2,
    HEIGHT_SCALE_M,
    LEG_RATE_SCALE_RAD_S,
    N_BASE_OBS,
    OBS_BOUND,
    PITCH_RATE_SCALE_RAD_S,
    PITCH_SCALE_RAD,
    TIME_SCALE_S,
)

__all__ = ["ACTION_MODES", "N_F", "N_PARAM_OBS", "PlanarRow", "apply_actions", "outcomes",
           "penalty", "reset_obs"]

#: ``action_mode`` names and their codes (as the first environment's).
ACTION_MODES: dict[str, int] = {"damping+ratchet": 0, "damping": 1, "ratchet": 2}

_STATE = PK.STATE
_ACC = PK.ACC


class PlanarRow(Layout):
    """The per-lander row of the planar control step."""

    CMIN = auto()  # lowest commanded damping [N m s/rad]
    CMAX = auto()  # highest commanded damping [N m s/rad]
    CPASSIVE = auto()  # the leg's passive hinge damping (effective_hinge_damping)
    MODE = auto()  # ACTION_MODES code
    NSUB = auto()  # physics substeps per control step
    SIMDT = auto()  # [s]
    CTRLDT = auto()  # [s]
    # (tau / ctrl_dt)(1 - exp(-ctrl_dt / tau)): the lag's mean over a step (0: none)
    LAG_MEAN = auto()
    LAG_DECAY = auto()  # exp(-ctrl_dt / tau) (0: no lag)
    DELAY_STEPS = auto()  # control steps the ratchet command must be held before the pawl engages
    C1_STATE = auto()  # the damper's lagged commanded damping now, leg 1 [N m s/rad]
    C23_STATE = auto()  # ... legs 2-3
    C1_NOW = auto()  # commanded damping in force over the last step (its mean), leg 1
    C23_NOW = auto()
    HOLD1 = auto()  # consecutive steps the ratchet of leg 1 has been commanded
    HOLD23 = auto()
    R1_NOW = auto()  # ratchet of leg 1 engaged during the last step (0/1)
    R23_NOW = auto()
    G = auto()  # gravity [m/s^2]
    SA = auto()  # sin, cos of the slope
    CA = auto()
    H = auto()  # chassis CoM above the hinge plane [m]
    S = auto()  # leg length [m]
    PHI_END = auto()  # deflection at full stroke [rad]
    STROKE = auto()  # available stroke [m]
    BEST = auto()  # best possible deceleration v_n^2 / (2 Y_available) [m/s^2]
    N_TD = auto()  # the chassis CoM's height above the ground at touchdown [m]
    T_TD = auto()  # the total CoM along the slope at touchdown [m]
    DEPART_H = auto()  # departure: predicted rise above the touchdown height [m]
    SETTLE_HOLD = auto()  # [s] (planar_metrics.SETTLE_HOLD_S)
    WPEAK = auto()  # reward weights
    WREB = auto()
    WBOT = auto()
    WSLIDE = auto()
    WFAIL = auto()
    P = auto()  # running peak deceleration / best possible
    R = auto()  # running rebound height / stroke
    B = auto()  # bottomed out (0/1)
    SL = auto()  # running |slide| / leg length
    F = auto()  # failed: tipped over, crashed or departed (0/1)
    DEPARTED = auto()  # the lander has left the ground for good (0/1)
    VCX0 = auto()  # chassis CoM velocity at the start of the step [m/s] (accelerometer)
    VCY0 = auto()
    STEPS = auto()  # control steps taken
    MAX_STEPS = auto()  # truncation after this many (0: never)
    REWARD = auto()  # outputs of the last step
    TERM = auto()
    TRUNC = auto()
    SETTLED = auto()
    STATUS = auto()  # 0 fine, 1 the state went non-finite, 2 the action was not finite
    ACTIVE = auto()  # 1 if the lander takes this step
    XPARAM = auto()  # first of N_PARAM_OBS normalised episode parameters (observe_params)


N_PARAM_OBS = _observation.N_PARAM_OBS
if PlanarRow.XPARAM != len(PlanarRow) - 1:  # the parameter observations fill the row's end
    raise RuntimeError("PlanarRow.XPARAM must be the row layout's last entry")
N_F = PlanarRow.XPARAM + N_PARAM_OBS
_N_GEO = 8

_cached = cached_njit(PK, _observation)


@nb.njit(**INLINE)
def penalty(w_peak, w_rebound, w_bottom, w_slide, w_fail, peak_over_best, rebound_over_stroke,
            bottomed, slide_over_leg, failed):
    """The weighted metrics whose negative is the episode's return (VRDPlanarLanderEnv's
    Rewards); a step's reward is minus the penalty of the increments over the step."""
    return (w_peak * peak_over_best + w_rebound * rebound_over_stroke + w_bottom * bottomed
            + w_slide * slide_over_leg + w_fail * failed)


@nb.njit(**INLINE)
def _clip(x, lo, hi):
    return min(max(x, lo), hi)


@nb.njit(**INLINE)
def _com_velocity(state, f, i):
    """The chassis CoM's velocity (x, y) [m/s]: O's plus the pitch rate about O."""
    h = f[i, PlanarRow.H]
    psi = state[i, _STATE.PITCH]
    vp = state[i, _STATE.VPITCH]
    return (state[i, _STATE.VX] - h * vp * math.cos(psi),
            state[i, _STATE.VY] - h * vp * math.sin(psi))


@nb.njit(**INLINE)
def _write_obs(state, f, i, obs, o, fx, fy, d1, d2, t):
    """Lander ``i``'s observation into row ``o`` of ``obs``: ``(fx, fy)`` the specific force of
    the chassis CoM in the world frame [m/s^2], ``d1``, ``d2`` the feet's distances from the
    ground [m], ``t`` the time since the first contact [s]."""
    b = OBS_BOUND
    psi = state[i, _STATE.PITCH]
    c = math.cos(psi)
    s = math.sin(psi)
    altitude = (f[i, PlanarRow.SA] * state[i, _STATE.X] + f[i, PlanarRow.CA] * state[i, _STATE.Y]
                ) / f[i, PlanarRow.CA]
    cmax = f[i, PlanarRow.CMAX]
    phi_end = f[i, PlanarRow.PHI_END]
    obs[o, 0] = _clip((c * fx + s * fy) / ACCEL_SCALE_M_S2, -b, b)
    obs[o, 1] = _clip((-s * fx + c * fy) / ACCEL_SCALE_M_S2, -b, b)
    obs[o, 2] = _clip(state[i, _STATE.VPITCH] / PITCH_RATE_SCALE_RAD_S, -b, b)
    obs[o, 3] = _clip(psi / PITCH_SCALE_RAD, -b, b)
    obs[o, 4] = _clip(altitude / HEIGHT_SCALE_M, -b, b)
    obs[o, 5] = _clip(state[i, _STATE.PHI1] / phi_end, -b, b)
    obs[o, 6] = _clip(state[i, _STATE.PHI23] / phi_end, -b, b)
    obs[o, 7] = _clip(state[i, _STATE.VPHI1] / LEG_RATE_SCALE_RAD_S, -b, b)
    obs[o, 8] = _clip(state[i, _STATE.VPHI23] / LEG_RATE_SCALE_RAD_S, -b, b)
    obs[o, 9] = 1.0 if d1 < 0.0 else 0.0
    obs[o, 10] = 1.0 if d2 < 0.0 else 0.0
    obs[o, 11] = f[i, PlanarRow.R1_NOW]
    obs[o, 12] = f[i, PlanarRow.R23_NOW]
    obs[o, 13] = _clip(f[i, PlanarRow.C1_NOW] / cmax, 0.0, b)
    obs[o, 14] = _clip(f[i, PlanarRow.C23_NOW] / cmax, 0.0, b)
    obs[o, 15] = _clip(t / TIME_SCALE_S, 0.0, b)
    for k in range(obs.shape[1] - N_BASE_OBS):
        obs[o, N_BASE_OBS + k] = f[i, PlanarRow.XPARAM + k]


@_cached
def reset_obs(state, params, f, i, obs, geo):
    """Lander ``i``'s observation at its first foot contact into the 1-D ``obs`` (the
    accelerometer reads 0: free fall); ``geo`` (1, 8) scratch."""
    PK.geometry_batch(state[i:i + 1], params[i:i + 1], geo)
    _write_obs(state, f, i, obs.reshape((1, obs.shape[0])), 0, 0.0, 0.0, geo[0, 3], geo[0, 4],
               0.0)


@nb.njit(**INLINE)
def _damper(f, i, u, state_col):
    """The commanded damping ``u`` [N m s/rad] through the damper's first-order lag: the lagged
    value's mean over the coming step (what the kernel holds), the state advanced exactly."""
    x = f[i, state_col]
    mean = u + (x - u) * f[i, PlanarRow.LAG_MEAN]
    f[i, state_col] = u + (x - u) * f[i, PlanarRow.LAG_DECAY]
    return mean


@_cached
def apply_actions(state, f, actions, skip, controls, active):
    """Every lander's action onto its actuators and the kernel's controls for the coming step;
    returns 1 if a stepping lander's action is not finite (that lander does not step)."""
    bad = 0
    for i in range(state.shape[0]):
        if skip[i]:
            f[i, PlanarRow.ACTIVE] = 0.0
            active[i] = False
            continue
        a0 = actions[i, 0]
        a1 = actions[i, 1]
        a2 = actions[i, 2]
        a3 = actions[i, 3]
        if not (math.isfinite(a0) and math.isfinite(a1) and math.isfinite(a2)
                and math.isfinite(a3)):
            f[i, PlanarRow.STATUS] = 2.0
            f[i, PlanarRow.ACTIVE] = 0.0
            active[i] = False
            bad = 1
            continue
        mode = int(f[i, PlanarRow.MODE])
        cmin = f[i, PlanarRow.CMIN]
        span = f[i, PlanarRow.CMAX] - cmin
        c1 = cmin if mode == 2 else cmin + 0.5 * (_clip(a0, -1.0, 1.0) + 1.0) * span
        c23 = cmin if mode == 2 else cmin + 0.5 * (_clip(a2, -1.0, 1.0) + 1.0) * span
        c1 = _damper(f, i, c1, PlanarRow.C1_STATE)
        c23 = _damper(f, i, c23, PlanarRow.C23_STATE)
        # the pawl engages once the command has been held DELAY_STEPS steps; it lifts at once
        cmd1 = mode != 1 and a1 > 0.0
        cmd23 = mode != 1 and a3 > 0.0
        f[i, PlanarRow.HOLD1] = f[i, PlanarRow.HOLD1] + 1.0 if cmd1 else 0.0
        f[i, PlanarRow.HOLD23] = f[i, PlanarRow.HOLD23] + 1.0 if cmd23 else 0.0
        r1 = 1.0 if f[i, PlanarRow.HOLD1] > f[i, PlanarRow.DELAY_STEPS] else 0.0
        r23 = 1.0 if f[i, PlanarRow.HOLD23] > f[i, PlanarRow.DELAY_STEPS] else 0.0
        f[i, PlanarRow.C1_NOW] = c1
        f[i, PlanarRow.C23_NOW] = c23
        f[i, PlanarRow.R1_NOW] = r1
        f[i, PlanarRow.R23_NOW] = r23
        controls[i, PK.CONTROL.DAMPING1] = f[i, PlanarRow.CPASSIVE] + c1
        controls[i, PK.CONTROL.DAMPING23] = f[i, PlanarRow.CPASSIVE] + c23
        controls[i, PK.CONTROL.RATCHET1] = r1
        controls[i, PK.CONTROL.RATCHET23] = r23
        vcx, vcy = _com_velocity(state, f, i)
        f[i, PlanarRow.VCX0] = vcx
        f[i, PlanarRow.VCY0] = vcy
        f[i, PlanarRow.ACTIVE] = 1.0
        active[i] = True
    return bad


@nb.njit(**INLINE)
def running_quantities(state, acc, f, i, geo):
    """Lander ``i``'s running metrics (peak / best, rebound / stroke, bottomed out, |slide| /
    leg length, failed) from its accumulators and its geometry ``geo`` (8,), as the episode's
    metrics compute them (``planar_metrics.metrics_array``); updates the departure flag."""
    peak = acc[i, _ACC.PEAK_DEC] / f[i, PlanarRow.BEST]
    inverted = acc[i, _ACC.INVERTED] != 0.0
    n_s = acc[i, _ACC.N_INV] if inverted else acc[i, _ACC.N_MIN]
    rebound = acc[i, _ACC.N_MAX_POST] - n_s if inverted else 0.0
    rebound = 0.0 if 0.0 > rebound else rebound  # noqa: FURB136 (as the metrics: NaN kept)
    reb = rebound / f[i, PlanarRow.STROKE]
    bot = 1.0 if (acc[i, _ACC.BOTTOMED1] != 0.0) | (acc[i, _ACC.BOTTOMED23] != 0.0) else 0.0
    slide = abs(geo[7] - f[i, PlanarRow.T_TD]) / f[i, PlanarRow.S]
    n_c = geo[0]
    vn_c = geo[1]
    g_n = f[i, PlanarRow.G] * f[i, PlanarRow.CA]
    rise = n_c + vn_c * vn_c / (2.0 * g_n) - f[i, PlanarRow.N_TD]
    leaving = inverted & (geo[3] > 0.0) & (geo[4] > 0.0) & (vn_c > 0.0) & (
        rise > f[i, PlanarRow.DEPART_H])
    if leaving:
        f[i, PlanarRow.DEPARTED] = 1.0
    failed = 1.0 if ((acc[i, _ACC.TIPPED] != 0.0) | (acc[i, _ACC.CRASHED] != 0.0)
                     | (f[i, PlanarRow.DEPARTED] != 0.0)) else 0.0
    return peak, reb, bot, slide, failed


@_cached
def outcomes(state, acc, params, f, obs, rew, term, trunc, geo):
    """Every stepping lander's observation (rows of ``obs``), reward, flags and status after the
    kernel's substeps; returns (episodes that ended, landers gone non-finite). ``geo`` (N, 8)
    scratch for the landers' geometry (``planar_kernel.geometry_batch``)."""
    ended = 0
    bad = 0
    for i in range(state.shape[0]):
        if f[i, PlanarRow.ACTIVE] == 0.0:
            continue
        if acc[i, _ACC.NONFINITE] != 0.0:
            f[i, PlanarRow.STATUS] = 1.0
            bad += 1
            continue
        f[i, PlanarRow.STATUS] = 0.0
        PK.geometry_batch(state[i:i + 1], params[i:i + 1], geo[i:i + 1])
        g = geo[i]
        peak, reb, bot, slide, failed = running_quantities(state, acc, f, i, g)
        r = -penalty(f[i, PlanarRow.WPEAK], f[i, PlanarRow.WREB], f[i, PlanarRow.WBOT],
                     f[i, PlanarRow.WSLIDE], f[i, PlanarRow.WFAIL],
                     peak - f[i, PlanarRow.P], reb - f[i, PlanarRow.R], bot - f[i, PlanarRow.B],
                     slide - f[i, PlanarRow.SL], failed - f[i, PlanarRow.F])
        f[i, PlanarRow.REWARD] = r
        f[i, PlanarRow.P] = peak
        f[i, PlanarRow.R] = reb
        f[i, PlanarRow.B] = bot
        f[i, PlanarRow.SL] = slide
        f[i, PlanarRow.F] = failed
        t = acc[i, _ACC.T]
        settled = t - acc[i, _ACC.T_UNSETTLED] >= f[i, PlanarRow.SETTLE_HOLD]
        f[i, PlanarRow.STEPS] += 1.0
        done = settled | (failed != 0.0)
        f[i, PlanarRow.SETTLED] = 1.0 if settled else 0.0
        f[i, PlanarRow.TERM] = 1.0 if done else 0.0
        cut = ((not done) and f[i, PlanarRow.MAX_STEPS] > 0.0
               and f[i, PlanarRow.STEPS] >= f[i, PlanarRow.MAX_STEPS])
        f[i, PlanarRow.TRUNC] = 1.0 if cut else 0.0
        # the accelerometer: the CoM's mean acceleration over the step less gravity
        vcx, vcy = _com_velocity(state, f, i)
        dt = f[i, PlanarRow.CTRLDT]
        fx = (vcx - f[i, PlanarRow.VCX0]) / dt
        fy = (vcy - f[i, PlanarRow.VCY0]) / dt + f[i, PlanarRow.G]
        _write_obs(state, f, i, obs, i, fx, fy, g[3], g[4], t)
        rew[i] = r
        term[i] = done
        trunc[i] = cut
        if done or cut:
            ended += 1
    return ended, bad
