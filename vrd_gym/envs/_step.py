"""The compiled control step shared by :class:`VRDLanderEnv` and :class:`VRDLanderVectorEnv`.

One call advances one or many landers by one control interval: it maps the action onto the hinge
damping and the ratchet, runs the physics kernel's substeps, and computes the observation, the
reward increment and the termination flags, so that the Python side of ``step`` does almost
nothing. The single and the vector environment run the same code (``_control_block`` around the
kernel's ``run_block``, a block of one for the single env), which is what makes them bitwise
identical.

Every per-lander constant and running quantity lives in one float64 row (columns
:class:`EnvRow`), so a call passes few arguments (numba's dispatch cost grows with their number).
"""

from __future__ import annotations

import math
from enum import auto
from typing import Any

import numba as nb
import numpy as np

from ..physics import kernel as K
from ..physics import laws, layout
from ..physics import metrics as M
from ..physics.jit import INLINE, cached_njit
from ..physics.kernel import Acc, State
from ..physics.layout import Layout, legacy_names
from ..physics.threads import Stepper
from . import observation as _observation
from .observation import (
    ACCEL_SCALE_M_S2,
    HEIGHT_SCALE_M,
    N_BASE_OBS,
    OBS_BOUND,
    RATE_SCALE_RAD_S,
    TIME_SCALE_S,
    VELOCITY_SCALE_M_S,
)

__all__ = [
    "ACTION_MODES",
    "N_BASE_OBS",
    "N_F",
    "N_PARAM_OBS",
    "OBS_BOUND",
    "EnvRow",
    "episode_infos",
    "friction_locked",
    "penalty",
    "reset_obs",
    "step_batch",
    "step_one",
]

#: ``action_mode`` names and their codes in ``F_MODE``.
ACTION_MODES: dict[str, int] = {"damping+ratchet": 0, "damping": 1, "ratchet": 2}

# ----------------------------------------------------------------- the per-lander row --
class EnvRow(Layout):
    """The per-lander row of the control step: the episode's constants and running quantities."""

    CMIN = auto()  # lowest commanded damping [N m s/rad]
    CMAX = auto()  # highest commanded damping [N m s/rad]
    CPASSIVE = auto()  # passive hinge damping of the episode (effective_hinge_damping)
    BEST = auto()  # best possible deceleration v^2 / (2 Y_available) [m/s^2]
    STROKE = auto()  # available stroke [m]
    WPEAK = auto()  # reward weights (see penalty)
    WREB = auto()
    WBOT = auto()
    WCRASH = auto()
    NSUB = auto()  # physics substeps per control step
    SIMDT = auto()  # [s]
    CTRLDT = auto()  # [s]
    MODE = auto()  # ACTION_MODES code
    G = auto()  # gravity [m/s^2]
    S = auto()  # leg length [m]
    TH0 = auto()  # rest angle of the leg [rad]
    PHI_END = auto()  # deflection at full stroke [rad]
    MT = auto()  # m/3 + m_l [kg]
    MLA = auto()  # m_l a [kg m]
    J = auto()  # m_l a^2 + I [kg m^2]
    KE_SETTLE = auto()  # kinetic energy below which the lander may count as settled [J]
    CLEAR_SETTLE = auto()  # foot height at or below which it may count as settled [m]
    STEPS_SETTLE = auto()  # control steps the settle condition must hold
    MAX_STEPS = auto()  # truncation after this many steps (0: never)
    P = auto()  # running peak deceleration / best possible
    R = auto()  # running rebound height / stroke
    B = auto()  # bottomed out (0/1)
    C = auto()  # crashed (0/1)
    SETTLE_COUNT = auto()  # consecutive steps the settle condition has held
    C_NOW = auto()  # hinge damping in force during the last step [N m s/rad]
    RATCHET_NOW = auto()  # ratchet engaged during the last step (0/1)
    STEPS = auto()  # control steps taken this episode
    REWARD = auto()  # outputs of the last step
    TERM = auto()
    TRUNC = auto()
    SETTLED = auto()
    STATUS = auto()  # 0 fine, 1 the state went non-finite, 2 the action was not finite
    VY0 = auto()  # chassis velocity at the start of the step [m/s] (for the accelerometer)
    DAMPING = auto()  # hinge damping of this step, passive + commanded [N m s/rad] (the kernel's)
    ACTIVE = auto()  # 1 if the lander takes this step (not skipped, action finite)
    # the damper's lag: its mean over a step, (tau/ctrl_dt)(1 - e^(-ctrl_dt/tau)); 0: none
    LAG_MEAN = auto()
    LAG_DECAY = auto()  # e^(-ctrl_dt/tau); 0: no lag
    C_STATE = auto()  # the lagged commanded damping now [N m s/rad]
    DELAY_STEPS = auto()  # steps the ratchet command must be held before the pawl engages
    HOLD = auto()  # consecutive steps the ratchet has been commanded
    XPARAM = auto()  # first of N_PARAM_OBS normalised episode parameters (observe_params)


N_PARAM_OBS = 5
if EnvRow.XPARAM != len(EnvRow) - 1:  # the parameter observations fill the row's end
    raise RuntimeError("EnvRow.XPARAM must be the row layout's last entry")
N_F = EnvRow.XPARAM + N_PARAM_OBS
_LEGACY = legacy_names("F_", EnvRow)


def __getattr__(name: str) -> Any:
    """The flat names the layout replaced (``F_CMIN`` is ``EnvRow.CMIN``), for code not moved."""
    try:
        return _LEGACY[name]
    except KeyError:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}") from None


# ------------------------------------------------------------------ the observation --
# The channels' scales (imported above) and their order are the observation layout's, defined
# once in observation.py; the privileged channels are the row's F_XPARAM block.
if _observation.N_PARAM_OBS != N_PARAM_OBS:
    raise RuntimeError(f"the observation layout has {_observation.N_PARAM_OBS} parameter "
                       f"channels, the step's row {N_PARAM_OBS}")

_run_block = K.run_block
# every entry point compiles in the kernel's run_block, the laws and metrics it inlines and the
# observation layout's scales
_cached = cached_njit(K, M, laws, layout, _observation)
# (the helpers below are inlined, compiled only when an entry point misses its cache)


@nb.njit(**INLINE)
def penalty(w_peak, w_rebound, w_bottom, w_crash, peak_over_best, rebound_over_stroke, bottomed,
            crashed):
    """The weighted metrics whose negative is the episode's return (VRDLanderEnv's Rewards):
    ``w_peak peak_over_best + w_rebound rebound / stroke + w_bottom bottomed_out + w_crash
    crashed``. A step's reward is minus the penalty of the metrics' increments over the step,
    so the rewards of an episode add up to minus the penalty of its metrics."""
    return (w_peak * peak_over_best + w_rebound * rebound_over_stroke + w_bottom * bottomed
            + w_crash * crashed)


@nb.njit(**INLINE)
def _clip(x, lo, hi):
    return min(max(x, lo), hi)


@nb.njit(**INLINE)
def _obs_values(state, acc, f, i, accel, foot):
    """The nine normalised base observations of lander ``i`` (see VRDLanderEnv); ``accel`` is
    the accelerometer's reading [m/s^2], ``foot`` the foot height [m]. Clips and flags are
    selects: data-dependent branches would mispredict."""
    b = OBS_BOUND
    return (
        _clip(state[i, State.Y] / HEIGHT_SCALE_M, -b, b),
        _clip(state[i, State.VY] / VELOCITY_SCALE_M_S, -b, b),
        _clip(accel / ACCEL_SCALE_M_S2, -b, b),
        _clip(state[i, State.PHI] / f[i, EnvRow.PHI_END], -b, b),
        _clip(state[i, State.VPHI] / RATE_SCALE_RAD_S, -b, b),
        1.0 if foot < 0.0 else 0.0,
        f[i, EnvRow.RATCHET_NOW],
        _clip(f[i, EnvRow.C_NOW] / f[i, EnvRow.CMAX], 0.0, b),
        _clip(acc[i, Acc.T] / TIME_SCALE_S, 0.0, b),
    )


@nb.njit(**INLINE)
def _store_obs(obs, o, values, f, i):
    """``values`` (the nine of _obs_values) and lander ``i``'s parameter observations into row
    ``o`` of ``obs``. Everything indexes the 2-D arrays directly: row views would cost numba a
    reference count update each."""
    for k in range(N_BASE_OBS):
        obs[o, k] = values[k]
    for k in range(obs.shape[1] - N_BASE_OBS):
        obs[o, N_BASE_OBS + k] = f[i, EnvRow.XPARAM + k]


@nb.njit(**INLINE)
def _foot_height(state, acc, f, i):
    """Lander ``i``'s foot height after its step [m] (with the kernel's sin of theta)."""
    return state[i, State.Y] + f[i, EnvRow.S] * acc[i, Acc.SIN_TH]


@nb.njit(**INLINE)
def _write_obs_block(state, acc, f, obs, lo, hi):
    """The observations of the landers ``lo`` to ``hi - 1`` that took the step (rows of ``obs``).

    One loop that only reads the state and writes ``obs``, with the accelerometer and the foot
    height computed in it, so that the compiler can vectorise it."""
    for i in range(lo, hi):
        if f[i, EnvRow.ACTIVE] == 0.0:
            continue
        accel = (state[i, State.VY] - f[i, EnvRow.VY0]) / f[i, EnvRow.CTRLDT] + f[i, EnvRow.G]
        values = _obs_values(state, acc, f, i, accel, _foot_height(state, acc, f, i))
        for k in range(N_BASE_OBS):
            obs[i, k] = values[k]
    for k in range(obs.shape[1] - N_BASE_OBS):
        for i in range(lo, hi):
            if f[i, EnvRow.ACTIVE] != 0.0:
                obs[i, N_BASE_OBS + k] = f[i, EnvRow.XPARAM + k]


@nb.njit(**INLINE)
def _lander_action(f, i, a0, a1):
    """Lander ``i``'s action onto its hinge damping and ratchet for the coming interval."""
    if not (math.isfinite(a0) and math.isfinite(a1)):
        f[i, EnvRow.STATUS] = 2.0
        f[i, EnvRow.ACTIVE] = 0.0
        return
    mode = int(f[i, EnvRow.MODE])
    cmin = f[i, EnvRow.CMIN]
    if mode == 2:  # ratchet only: the damper holds its lowest setting
        c_cmd = cmin
    else:
        u = _clip(a0, -1.0, 1.0)
        c_cmd = cmin + 0.5 * (u + 1.0) * (f[i, EnvRow.CMAX] - cmin)
    # the actuators as they are (EnvConfig's damper_time_constant and ratchet_delay; with both
    # 0, the defaults, c_cmd + (x - c_cmd) * 0 is c_cmd to the bit and the pawl follows the
    # command): the damper's first-order lag, its state advanced exactly over the step and its
    # mean over the step held; the pawl engaged once commanded DELAY_STEPS steps
    x = f[i, EnvRow.C_STATE]
    f[i, EnvRow.C_STATE] = c_cmd + (x - c_cmd) * f[i, EnvRow.LAG_DECAY]
    c_cmd = c_cmd + (x - c_cmd) * f[i, EnvRow.LAG_MEAN]
    commanded = mode != 1 and a1 > 0.0
    f[i, EnvRow.HOLD] = f[i, EnvRow.HOLD] + 1.0 if commanded else 0.0
    engaged = commanded and f[i, EnvRow.HOLD] > f[i, EnvRow.DELAY_STEPS]
    f[i, EnvRow.C_NOW] = c_cmd
    f[i, EnvRow.RATCHET_NOW] = 1.0 if engaged else 0.0
    f[i, EnvRow.DAMPING] = f[i, EnvRow.CPASSIVE] + c_cmd
    f[i, EnvRow.ACTIVE] = 1.0


@nb.njit(**INLINE)
def _lander_outcome(state, acc, f, i):
    """Lander ``i``'s reward, status and episode flags after its physics substeps."""
    if acc[i, Acc.NONFINITE] != 0.0:
        f[i, EnvRow.STATUS] = 1.0
        return
    f[i, EnvRow.STATUS] = 0.0

    # running quantities whose increments are the reward (the return telescopes to them); the
    # conditions are selects, not branches: they are data-dependent and would mispredict
    peak = M.peak_over_best(acc[i, Acc.PEAK_DEC], f[i, EnvRow.BEST])
    inverted = acc[i, Acc.INVERTED] != 0.0
    reb = (M.rebound_height(inverted, acc[i, Acc.Y_MAX_POST], acc[i, Acc.Y_INV])
           / f[i, EnvRow.STROKE])
    bot = acc[i, Acc.BOTTOMED]
    crash = acc[i, Acc.CRASHED]
    f[i, EnvRow.REWARD] = -penalty(
        f[i, EnvRow.WPEAK], f[i, EnvRow.WREB], f[i, EnvRow.WBOT], f[i, EnvRow.WCRASH],
        peak - f[i, EnvRow.P], reb - f[i, EnvRow.R], bot - f[i, EnvRow.B], crash - f[i, EnvRow.C],
    )
    f[i, EnvRow.P] = peak
    f[i, EnvRow.R] = reb
    f[i, EnvRow.B] = bot
    f[i, EnvRow.C] = crash

    # settled: after the inversion point, foot on (or just above) the ground and the
    # lander's kinetic energy low, for EnvRow.STEPS_SETTLE consecutive control steps
    ke = laws.kinetic_energy(f[i, EnvRow.MT], f[i, EnvRow.MLA], f[i, EnvRow.J],
                             acc[i, Acc.COS_TH], state[i, State.VY], state[i, State.VPHI])
    calm = (inverted & (_foot_height(state, acc, f, i) <= f[i, EnvRow.CLEAR_SETTLE])
            & (ke <= f[i, EnvRow.KE_SETTLE]))
    f[i, EnvRow.SETTLE_COUNT] = f[i, EnvRow.SETTLE_COUNT] + 1.0 if calm else 0.0
    settled = f[i, EnvRow.SETTLE_COUNT] >= f[i, EnvRow.STEPS_SETTLE]
    f[i, EnvRow.STEPS] += 1.0
    term = settled | (crash != 0.0)
    f[i, EnvRow.SETTLED] = 1.0 if settled else 0.0
    f[i, EnvRow.TERM] = 1.0 if term else 0.0
    trunc = ((not term) and f[i, EnvRow.MAX_STEPS] > 0.0
             and f[i, EnvRow.STEPS] >= f[i, EnvRow.MAX_STEPS])
    f[i, EnvRow.TRUNC] = 1.0 if trunc else 0.0


@nb.njit(**INLINE)
def _control_block(state, acc, params, tables, f, actions, skip, obs, lo, hi):
    """One control step of landers ``lo`` to ``hi - 1`` (one kernel block) that ``skip`` spares.

    The physics substeps of the block run together (``kernel.run_block``, which reads each
    lander's damping, ratchet and whether it steps from its row of ``f``); every lander of the
    vector env shares ``sim_dt`` and the substep count, so the block takes them from its first.
    """
    for i in range(lo, hi):
        if skip[i]:
            f[i, EnvRow.ACTIVE] = 0.0
        else:
            _lander_action(f, i, actions[i, 0], actions[i, 1])
        f[i, EnvRow.VY0] = state[i, State.VY]
    _run_block(lo, hi, state, acc, params, tables, f[:, EnvRow.DAMPING],
               f[:, EnvRow.RATCHET_NOW], f[:, EnvRow.ACTIVE], int(f[lo, EnvRow.NSUB]),
               f[lo, EnvRow.SIMDT])
    for i in range(lo, hi):
        if f[i, EnvRow.ACTIVE] != 0.0:
            _lander_outcome(state, acc, f, i)
    _write_obs_block(state, acc, f, obs, lo, hi)


@nb.njit(**INLINE)
def _copy_outcomes(f, rew, term, trunc, lo, hi):
    """Rewards and flags of the block into the outputs; returns 2 x (episodes that ended) + 1
    if a lander's status is not fine (1 for a bad action or state, as ``EnvRow.STATUS``)."""
    ended = 0
    bad = 0
    for i in range(lo, hi):
        if f[i, EnvRow.STATUS] != 0.0:
            bad = 1
        if f[i, EnvRow.ACTIVE] != 0.0:
            rew[i] = f[i, EnvRow.REWARD]
            term[i] = f[i, EnvRow.TERM] != 0.0
            trunc[i] = f[i, EnvRow.TRUNC] != 0.0
            if term[i] or trunc[i]:
                ended += 1
    return 2 * ended + bad


@nb.njit(**INLINE)
def _step_block(state, acc, params, tables, f, actions, skip, obs, rew, term, trunc, b):
    """Block ``b`` of the batch: its control step and its outputs (see _copy_outcomes)."""
    lo = b * K.BLOCK
    hi = min(lo + K.BLOCK, state.shape[0])
    _control_block(state, acc, params, tables, f, actions, skip, obs, lo, hi)
    return _copy_outcomes(f, rew, term, trunc, lo, hi)


_NO_SKIP = np.zeros(1, dtype=np.bool_)  # (a compile-time constant inside step_one)


@_cached
def step_one(state, acc, params, tables, f, action, obs):
    """Lander 0 of the arrays; returns the reward (status and flags are in ``f[0]``)."""
    # (the block bounds as int64, not literal constants: the kernel's run_block then has the
    # vector env's signature and is compiled once for both)
    _control_block(state, acc, params, tables, f, action.reshape((1, 2)), _NO_SKIP,
                   obs.reshape((1, obs.shape[0])), np.int64(0), np.int64(1))
    return f[0, EnvRow.REWARD]


@_cached
def step_blocks(state, acc, params, tables, f, actions, skip, obs, rew, term, trunc, b_lo, b_hi):
    """The control step of blocks ``b_lo`` to ``b_hi - 1``; returns (episodes that ended,
    blocks holding a lander whose status is not fine). Blocks are independent: any split over
    threads gives the same numbers."""
    ended = 0
    bad = 0
    for b in range(b_lo, b_hi):
        code = _step_block(state, acc, params, tables, f, actions, skip, obs, rew, term, trunc, b)
        ended += code // 2
        bad += code % 2
    return ended, bad


@_cached
def reset_obs(state, acc, f, index, obs):
    """Lander ``index``'s observation at touchdown into the 1-D ``obs`` (the accelerometer
    reads 0: free fall)."""
    foot = state[index, State.Y] + f[index, EnvRow.S] * math.sin(f[index, EnvRow.TH0]
                                                              + state[index, State.PHI])
    _store_obs(obs.reshape((1, obs.shape[0])), 0, _obs_values(state, acc, f, index, 0.0, foot),
               f, index)


@nb.njit(**INLINE)
def friction_locked(mu, peak_fn, s, th0, m0, phi_max, phi_end, fraction):
    """The landing was locked by friction: the ground has friction (``mu``), the foot's peak
    load ``peak_fn`` [N] turned the leg (of length ``s`` [m], rest angle ``th0`` [rad]) harder
    than the spring's preload ``m0`` [N m], and the leg still turned less than ``fraction`` of
    its full-stroke angle ``phi_end`` [rad] (``max deflection`` ``phi_max``)."""
    return (mu > 0.0) & (peak_fn * s * math.cos(th0) > m0) & (phi_max < fraction * phi_end)


@_cached
def episode_infos(ended, state, acc, params, tables, damping, dt, f, state0, constants, energy0,
                  float_cols, bool_cols, never, lock_fraction, floats, flags):
    """The episode infos of the landers ``ended``: column ``i`` of ``floats`` gets lander
    ``i``'s float metrics (``float_cols`` of DropMetrics, then rebound over stroke and the
    episode's return; a metric DropMetrics leaves NaN, undefined in the episode, is ``never``),
    of ``flags`` its flags (``bool_cols``, then settled, success and friction-locked, see
    :func:`friction_locked` with ``lock_fraction``). The single environment's info is this
    function's too (``EnvConfig.episode_info``), so the two are the same numbers."""
    m = np.empty(M.N_METRICS)
    n_float = float_cols.size
    n_bool = bool_cols.size
    for r in range(ended.size):
        i = ended[r]
        damping[i] = f[i, EnvRow.CPASSIVE] + f[i, EnvRow.C_NOW]
        kinetic, potential, elastic = K._energy_one(state[i], params[i], tables, damping[i], dt)
        M.metrics_row(acc[i], state0[i, State.Y], constants[i], energy0[i],
                      kinetic + potential + elastic, m)
        for c in range(n_float):
            x = m[float_cols[c]]
            floats[c, i] = x if x == x else never
        for c in range(n_bool):
            flags[c, i] = m[bool_cols[c]] != 0.0
        bottomed = m[M.Metric.bottomed_out] != 0.0
        crashed = m[M.Metric.crashed] != 0.0
        stroke = constants[i, M.DropConst.AVAILABLE_STROKE]
        rebound_over_stroke = m[M.Metric.rebound_height] / stroke
        floats[n_float, i] = rebound_over_stroke
        floats[n_float + 1, i] = -penalty(
            f[i, EnvRow.WPEAK], f[i, EnvRow.WREB], f[i, EnvRow.WBOT], f[i, EnvRow.WCRASH],
            m[M.Metric.peak_over_best], rebound_over_stroke, 1.0 if bottomed else 0.0,
            1.0 if crashed else 0.0,
        )
        flags[n_bool, i] = f[i, EnvRow.SETTLED] != 0.0
        flags[n_bool + 1, i] = not (bottomed or crashed)
        flags[n_bool + 2, i] = friction_locked(
            params[i, K.Par.MU], m[M.Metric.peak_ground_force], f[i, EnvRow.S], f[i, EnvRow.TH0],
            params[i, K.Par.M0], m[M.Metric.max_deflection], f[i, EnvRow.PHI_END], lock_fraction)


def step_batch(
    state: np.ndarray,
    acc: np.ndarray,
    params: np.ndarray,
    tables: np.ndarray,
    f: np.ndarray,
    actions: np.ndarray,
    skip: np.ndarray,
    obs: np.ndarray,
    rew: np.ndarray,
    term: np.ndarray,
    trunc: np.ndarray,
    parallel: bool | Stepper,
) -> tuple[int, int]:
    """One control step of every lander whose ``skip`` is False.

    Returns (episodes that ended, blocks holding a lander whose status is not fine).
    ``parallel``: False runs the blocks on this thread, True on every available thread, a
    :class:`~vrd_gym.physics.threads.Stepper` on whichever of those it finds faster; the
    numbers are the same (each lander is computed by the same code, independently of the
    others)."""
    args = (state, acc, params, tables, f, actions, skip, obs, rew, term, trunc)
    n = K.n_blocks(state.shape[0])
    if parallel is False:
        return step_blocks(*args, 0, n)
    stepper = parallel if isinstance(parallel, Stepper) else Stepper(parallel=True)
    results = stepper.run(step_blocks, args, n)
    if len(results) == 1:
        return results[0]
    return sum(r[0] for r in results), sum(r[1] for r in results)
