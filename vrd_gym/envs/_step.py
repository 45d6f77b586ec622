"""The compiled control step shared by :class:`VRDLanderEnv` and :class:`VRDLanderVectorEnv`.

One call advances one or many landers by one control interval: it maps the action onto the hinge
damping and the ratchet, runs the physics kernel's substeps, and computes the observation, the
reward increment and the termination flags, so that the Python side of ``step`` does almost
nothing. The single and the vector environment run the same code (``_control_block`` around the
kernel's ``run_block``, a block of one for the single env), which is what makes them bitwise
identical.

Every per-lander constant and running quantity lives in one float64 row (``F_*`` columns below),
so a call passes few arguments (numba's dispatch cost grows with their number).
"""

from __future__ import annotations

import hashlib
import math

import numba as nb
import numpy as np

from ..physics import kernel as K
from ..physics import metrics as M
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
    "N_PARAM_OBS",
    "N_F",
    "OBS_BOUND",
    "episode_infos",
    "step_batch",
    "reset_obs",
    "step_one",
]

#: ``action_mode`` names and their codes in ``F_MODE``.
ACTION_MODES: dict[str, int] = {"damping+ratchet": 0, "damping": 1, "ratchet": 2}

# ----------------------------------------------------------------- the per-lander row --
F_CMIN = 0  # lowest commanded damping [N m s/rad]
F_CMAX = 1  # highest commanded damping [N m s/rad]
F_CPASSIVE = 2  # passive hinge damping of the episode (LanderParams.effective_hinge_damping)
F_BEST = 3  # best possible deceleration v^2 / (2 Y_available) [m/s^2]
F_STROKE = 4  # available stroke [m]
F_WPEAK = 5  # reward weights
F_WREB = 6
F_WBOT = 7
F_WCRASH = 8
F_NSUB = 9  # physics substeps per control step
F_SIMDT = 10  # [s]
F_CTRLDT = 11  # [s]
F_MODE = 12  # ACTION_MODES code
F_G = 13  # gravity [m/s^2]
F_S = 14  # leg length [m]
F_TH0 = 15  # rest angle of the leg [rad]
F_PHI_END = 16  # deflection at full stroke [rad]
F_MT = 17  # m/3 + m_l [kg]
F_MLA = 18  # m_l a [kg m]
F_J = 19  # m_l a^2 + I [kg m^2]
F_KE_SETTLE = 20  # kinetic energy below which the lander may count as settled [J]
F_CLEAR_SETTLE = 21  # foot height at or below which it may count as settled [m]
F_STEPS_SETTLE = 22  # control steps the settle condition must hold
F_MAX_STEPS = 23  # truncation after this many steps (0: never)
F_P = 24  # running peak deceleration / best possible
F_R = 25  # running rebound height / stroke
F_B = 26  # bottomed out (0/1)
F_C = 27  # crashed (0/1)
F_SETTLE_COUNT = 28  # consecutive steps the settle condition has held
F_C_NOW = 29  # hinge damping in force during the last step [N m s/rad]
F_RATCHET_NOW = 30  # ratchet engaged during the last step (0/1)
F_STEPS = 31  # control steps taken this episode
F_REWARD = 32  # outputs of the last step
F_TERM = 33
F_TRUNC = 34
F_SETTLED = 35
F_STATUS = 36  # 0 fine, 1 the state went non-finite, 2 the action was not finite
F_VY0 = 37  # chassis velocity at the start of the step [m/s] (for the accelerometer)
F_DAMPING = 38  # hinge damping of this step, passive + commanded [N m s/rad] (for the kernel)
F_ACTIVE = 39  # 1 if the lander takes this step (not skipped, action finite)
F_XPARAM = 40  # first of N_PARAM_OBS normalised episode parameters (observe_params)
N_PARAM_OBS = 5
N_F = F_XPARAM + N_PARAM_OBS

# ------------------------------------------------------------------ the observation --
# The channels' scales (imported above) and their order are the observation layout's, defined
# once in observation.py; the privileged channels are the row's F_XPARAM block.
assert _observation.N_PARAM_OBS == N_PARAM_OBS

_A_PEAK_DEC = K.A_PEAK_DEC
_A_INVERTED = K.A_INVERTED
_A_Y_INV = K.A_Y_INV
_A_Y_MAX_POST = K.A_Y_MAX_POST
_A_BOTTOMED = K.A_BOTTOMED
_A_CRASHED = K.A_CRASHED
_A_NONFINITE = K.A_NONFINITE
_A_T = K.A_T
_A_COS_TH = K.A_COS_TH
_A_SIN_TH = K.A_SIN_TH
_run_block = K.run_block


def _kernel_fingerprint() -> int:
    """A number that changes whenever the source of the physics kernel, the metrics or the
    observation layout (its scales) does.

    numba's cache checks only the source file of the cached function itself, not of the
    functions it calls, so a cached control step would keep a stale copy of the kernel. The
    fingerprint is captured in the closures below, and numba keys its cache on closure values.
    """
    sha = hashlib.sha256()
    for module, compiled in ((K, K.run_block), (M, M.metrics_row), (_observation, None)):
        try:
            with open(module.__file__, "rb") as fh:
                sha.update(fh.read())
        except OSError:  # no readable source: fall back to the compiled function's identity
            if compiled is not None:
                sha.update(repr(compiled.py_func.__code__.co_code).encode())
    digest = sha.hexdigest()
    return int(digest[:15], 16)


# The helpers are compiled only when an entry point below misses its cache (they are not cached
# themselves: their cache would not notice a change of the kernel either).
_inner = dict(nogil=True, error_model="numpy")
_jit = dict(nogil=True, cache=True, error_model="numpy")


@nb.njit(inline="always", **_inner)
def _clip(x, lo, hi):
    return min(max(x, lo), hi)


@nb.njit(inline="always", **_inner)
def _obs_values(state, acc, f, i, accel, foot):
    """The nine normalised base observations of lander ``i`` (see VRDLanderEnv); ``accel`` is
    the accelerometer's reading [m/s^2], ``foot`` the foot height [m]. Clips and flags are
    selects: data-dependent branches would mispredict."""
    b = OBS_BOUND
    return (
        _clip(state[i, 0] / HEIGHT_SCALE_M, -b, b),
        _clip(state[i, 1] / VELOCITY_SCALE_M_S, -b, b),
        _clip(accel / ACCEL_SCALE_M_S2, -b, b),
        _clip(state[i, 2] / f[i, F_PHI_END], -b, b),
        _clip(state[i, 3] / RATE_SCALE_RAD_S, -b, b),
        1.0 if foot < 0.0 else 0.0,
        f[i, F_RATCHET_NOW],
        _clip(f[i, F_C_NOW] / f[i, F_CMAX], 0.0, b),
        _clip(acc[i, _A_T] / TIME_SCALE_S, 0.0, b),
    )


@nb.njit(inline="always", **_inner)
def _store_obs(obs, o, values, f, i):
    """``values`` (the nine of _obs_values) and lander ``i``'s parameter observations into row
    ``o`` of ``obs``. Everything indexes the 2-D arrays directly: row views would cost numba a
    reference count update each."""
    for k in range(N_BASE_OBS):
        obs[o, k] = values[k]
    for k in range(obs.shape[1] - N_BASE_OBS):
        obs[o, N_BASE_OBS + k] = f[i, F_XPARAM + k]


@nb.njit(inline="always", **_inner)
def _write_obs_block(state, acc, f, obs, lo, hi):
    """The observations of the landers ``lo`` to ``hi - 1`` that took the step (rows of ``obs``).

    One loop that only reads the state and writes ``obs``, with the accelerometer and the foot
    height computed in it, so that the compiler can vectorise it."""
    for i in range(lo, hi):
        if f[i, F_ACTIVE] == 0.0:
            continue
        accel = (state[i, 1] - f[i, F_VY0]) / f[i, F_CTRLDT] + f[i, F_G]
        foot = state[i, 0] + f[i, F_S] * acc[i, _A_SIN_TH]
        values = _obs_values(state, acc, f, i, accel, foot)
        for k in range(N_BASE_OBS):
            obs[i, k] = values[k]
    for k in range(obs.shape[1] - N_BASE_OBS):
        for i in range(lo, hi):
            if f[i, F_ACTIVE] != 0.0:
                obs[i, N_BASE_OBS + k] = f[i, F_XPARAM + k]


@nb.njit(inline="always", **_inner)
def _lander_action(f, i, a0, a1):
    """Lander ``i``'s action onto its hinge damping and ratchet for the coming interval."""
    if not (math.isfinite(a0) and math.isfinite(a1)):
        f[i, F_STATUS] = 2.0
        f[i, F_ACTIVE] = 0.0
        return
    mode = int(f[i, F_MODE])
    cmin = f[i, F_CMIN]
    if mode == 2:  # ratchet only: the damper holds its lowest setting
        c_cmd = cmin
    else:
        u = _clip(a0, -1.0, 1.0)
        c_cmd = cmin + 0.5 * (u + 1.0) * (f[i, F_CMAX] - cmin)
    engaged = mode != 1 and a1 > 0.0
    f[i, F_C_NOW] = c_cmd
    f[i, F_RATCHET_NOW] = 1.0 if engaged else 0.0
    f[i, F_DAMPING] = f[i, F_CPASSIVE] + c_cmd
    f[i, F_ACTIVE] = 1.0


@nb.njit(inline="always", **_inner)
def _lander_outcome(state, acc, f, i):
    """Lander ``i``'s reward, status and episode flags after its physics substeps."""
    if acc[i, _A_NONFINITE] != 0.0:
        f[i, F_STATUS] = 1.0
        return
    f[i, F_STATUS] = 0.0

    # running quantities whose increments are the reward (the return telescopes to them); the
    # conditions are selects, not branches: they are data-dependent and would mispredict
    peak = acc[i, _A_PEAK_DEC] / f[i, F_BEST]
    inverted = acc[i, _A_INVERTED] != 0.0
    reb = acc[i, _A_Y_MAX_POST] - acc[i, _A_Y_INV] if inverted else 0.0
    reb = 0.0 if reb < 0.0 else reb
    reb = reb / f[i, F_STROKE]
    bot = acc[i, _A_BOTTOMED]
    crash = acc[i, _A_CRASHED]
    f[i, F_REWARD] = -(
        f[i, F_WPEAK] * (peak - f[i, F_P])
        + f[i, F_WREB] * (reb - f[i, F_R])
        + f[i, F_WBOT] * (bot - f[i, F_B])
        + f[i, F_WCRASH] * (crash - f[i, F_C])
    )
    f[i, F_P] = peak
    f[i, F_R] = reb
    f[i, F_B] = bot
    f[i, F_C] = crash

    # settled: after the inversion point, foot on (or just above) the ground and the
    # lander's kinetic energy low, for F_STEPS_SETTLE consecutive control steps
    vy = state[i, 1]
    vphi = state[i, 3]
    foot = state[i, 0] + f[i, F_S] * acc[i, _A_SIN_TH]  # (the kernel's cos and sin of theta)
    ke = 0.5 * (f[i, F_MT] * vy * vy + 2.0 * f[i, F_MLA] * acc[i, _A_COS_TH] * vy * vphi
                + f[i, F_J] * vphi * vphi)
    calm = inverted & (foot <= f[i, F_CLEAR_SETTLE]) & (ke <= f[i, F_KE_SETTLE])
    f[i, F_SETTLE_COUNT] = f[i, F_SETTLE_COUNT] + 1.0 if calm else 0.0
    settled = f[i, F_SETTLE_COUNT] >= f[i, F_STEPS_SETTLE]
    f[i, F_STEPS] += 1.0
    term = settled | (crash != 0.0)
    f[i, F_SETTLED] = 1.0 if settled else 0.0
    f[i, F_TERM] = 1.0 if term else 0.0
    trunc = (not term) and f[i, F_MAX_STEPS] > 0.0 and f[i, F_STEPS] >= f[i, F_MAX_STEPS]
    f[i, F_TRUNC] = 1.0 if trunc else 0.0


@nb.njit(inline="always", **_inner)
def _control_block(state, acc, params, tables, f, actions, skip, obs, lo, hi):
    """One control step of landers ``lo`` to ``hi - 1`` (one kernel block) that ``skip`` spares.

    The physics substeps of the block run together (``kernel.run_block``, which reads each
    lander's damping, ratchet and whether it steps from its row of ``f``); every lander of the
    vector env shares ``sim_dt`` and the substep count, so the block takes them from its first.
    """
    for i in range(lo, hi):
        if skip[i]:
            f[i, F_ACTIVE] = 0.0
        else:
            _lander_action(f, i, actions[i, 0], actions[i, 1])
        f[i, F_VY0] = state[i, 1]
    _run_block(lo, hi, state, acc, params, tables, f[:, F_DAMPING], f[:, F_RATCHET_NOW],
               f[:, F_ACTIVE], int(f[lo, F_NSUB]), f[lo, F_SIMDT])
    for i in range(lo, hi):
        if f[i, F_ACTIVE] != 0.0:
            _lander_outcome(state, acc, f, i)
    _write_obs_block(state, acc, f, obs, lo, hi)


@nb.njit(inline="always", **_inner)
def _copy_outcomes(f, rew, term, trunc, lo, hi):
    """Rewards and flags of the block into the outputs; returns 2 x (episodes that ended) + 1
    if a lander's status is not fine (1 for a bad action or state, as ``F_STATUS``)."""
    ended = 0
    bad = 0
    for i in range(lo, hi):
        if f[i, F_STATUS] != 0.0:
            bad = 1
        if f[i, F_ACTIVE] != 0.0:
            rew[i] = f[i, F_REWARD]
            term[i] = f[i, F_TERM] != 0.0
            trunc[i] = f[i, F_TRUNC] != 0.0
            if term[i] or trunc[i]:
                ended += 1
    return 2 * ended + bad


@nb.njit(inline="always", **_inner)
def _step_block(state, acc, params, tables, f, actions, skip, obs, rew, term, trunc, b):
    """Block ``b`` of the batch: its control step and its outputs (see _copy_outcomes)."""
    lo = b * K.BLOCK
    hi = min(lo + K.BLOCK, state.shape[0])
    _control_block(state, acc, params, tables, f, actions, skip, obs, lo, hi)
    return _copy_outcomes(f, rew, term, trunc, lo, hi)


_NO_SKIP = np.zeros(1, dtype=np.bool_)  # (a compile-time constant inside step_one)


def _build(fingerprint: int):
    """The cached entry points, keyed on the kernel's fingerprint (see _kernel_fingerprint)."""

    @nb.njit(**_jit)
    def step_one(state, acc, params, tables, f, action, obs):
        """Lander 0 of the arrays; returns the reward (status and flags are in ``f[0]``)."""
        if fingerprint == 0:  # never true: keeps the kernel's fingerprint in the cache key
            return 0.0
        _control_block(state, acc, params, tables, f, action.reshape((1, 2)), _NO_SKIP,
                       obs.reshape((1, obs.shape[0])), 0, 1)
        return f[0, F_REWARD]

    @nb.njit(**_jit)
    def step_batch_serial(state, acc, params, tables, f, actions, skip, obs, rew, term, trunc):
        if fingerprint == 0:
            return 0, 0
        ended = 0
        bad = 0
        for b in range((state.shape[0] + K.BLOCK - 1) // K.BLOCK):
            code = _step_block(state, acc, params, tables, f, actions, skip, obs, rew, term,
                               trunc, b)
            ended += code // 2
            bad += code % 2
        return ended, bad

    @nb.njit(parallel=True, **_jit)
    def step_batch_parallel(state, acc, params, tables, f, actions, skip, obs, rew, term, trunc):
        if fingerprint == 0:
            return 0, 0
        ended = 0
        bad = 0
        for b in nb.prange((state.shape[0] + K.BLOCK - 1) // K.BLOCK):
            code = _step_block(state, acc, params, tables, f, actions, skip, obs, rew, term,
                               trunc, b)
            ended += code // 2
            bad += code % 2
        return ended, bad

    @nb.njit(**_jit)
    def reset_obs(state, acc, f, index, obs):
        """Lander ``index``'s observation at touchdown into the 1-D ``obs`` (the accelerometer
        reads 0: free fall)."""
        if fingerprint == 0:
            return
        foot = state[index, 0] + f[index, F_S] * math.sin(f[index, F_TH0] + state[index, 2])
        _store_obs(obs.reshape((1, obs.shape[0])), 0, _obs_values(state, acc, f, index, 0.0, foot),
                   f, index)

    @nb.njit(**_jit)
    def episode_infos(ended, state, acc, params, tables, damping, dt, f, state0, constants,
                      energy0, float_cols, bool_cols, floats, flags):
        """The episode infos of the landers ``ended``: column ``i`` of ``floats`` gets lander
        ``i``'s float metrics (``float_cols`` of DropMetrics, then rebound over stroke and the
        episode's return), of ``flags`` its flags (``bool_cols``, then settled and success).
        The same arithmetic as ``EnvConfig.episode_info`` of one lander."""
        if fingerprint == 0:
            return
        m = np.empty(M.N_METRICS)
        n_float = float_cols.size
        n_bool = bool_cols.size
        for r in range(ended.size):
            i = ended[r]
            damping[i] = f[i, F_CPASSIVE] + f[i, F_C_NOW]
            kinetic, potential, elastic = K._energy_one(state[i], params[i], tables, damping[i],
                                                        dt)
            M.metrics_row(acc[i], state0[i, 0], constants[i], energy0[i],
                          kinetic + potential + elastic, m)
            for c in range(n_float):
                floats[c, i] = m[float_cols[c]]
            for c in range(n_bool):
                flags[c, i] = m[bool_cols[c]] != 0.0
            bottomed = m[_M_BOTTOMED] != 0.0
            crashed = m[_M_CRASHED] != 0.0
            rebound_over_stroke = m[_M_REBOUND] / constants[i, M.C_AVAILABLE_STROKE]
            floats[n_float, i] = rebound_over_stroke
            floats[n_float + 1, i] = -(
                f[i, F_WPEAK] * m[_M_PEAK_OVER_BEST] + f[i, F_WREB] * rebound_over_stroke
                + f[i, F_WBOT] * (1.0 if bottomed else 0.0)
                + f[i, F_WCRASH] * (1.0 if crashed else 0.0)
            )
            flags[n_bool, i] = f[i, F_SETTLED] != 0.0
            flags[n_bool + 1, i] = not (bottomed or crashed)

    return step_one, step_batch_serial, step_batch_parallel, reset_obs, episode_infos


_M_BOTTOMED = M.METRIC_NAMES.index("bottomed_out")
_M_CRASHED = M.METRIC_NAMES.index("crashed")
_M_REBOUND = M.METRIC_NAMES.index("rebound_height")
_M_PEAK_OVER_BEST = M.METRIC_NAMES.index("peak_over_best")

step_one, _step_batch_serial, _step_batch_parallel, reset_obs, episode_infos = _build(
    _kernel_fingerprint()
)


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
    parallel: bool,
) -> tuple[int, int]:
    """One control step of every lander whose ``skip`` is False, in one compiled call.

    Returns (episodes that ended, blocks holding a lander whose status is not fine). The
    multi-threaded loop gives the same numbers as the serial one (each lander is computed by
    the same code, independently of the others).
    """
    fn = _step_batch_parallel if parallel else _step_batch_serial
    return fn(state, acc, params, tables, f, actions, skip, obs, rew, term, trunc)
