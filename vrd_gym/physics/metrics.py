"""The paper's landing metrics (Secs 2, 3.4, 4) from the kernel's running accumulators.

Decelerations are reported two ways (both positive when the chassis is being slowed):

* ``peak_deceleration``: the kinematic ``y_G''`` of the chassis (the paper's ``y_G,max``),
* ``peak_specific_force``: ``y_G'' + g``, what an accelerometer on the payload reads.

Interpretations (docs/model.md): Eq 30's ``E_d / Y_d`` is read per unit chassis mass with E_d the
chassis' kinetic energy at touchdown (the value Table 2 prints, ``E_d = (m/3) g H``), so the
theoretical best is ``v^2 / (2 Y_d)``: the constant deceleration that stops the chassis in the
deceleration space this landing used. ``best_possible_deceleration`` uses the full available
stroke instead and so depends on the drop only (the environment's reward normaliser).
``eta_E_eff`` applies Eq 4 to the deceleration history: mean over peak in the deceleration phase.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields

import numba as nb
import numpy as np

from ..params import LanderParams
from . import kernel as K

__all__ = [
    "BOOL_METRICS",
    "METRIC_NAMES",
    "DropMetrics",
    "drop_constants",
    "metrics_batch",
    "metrics_from_acc",
    "metrics_row",
]


@dataclass(frozen=True)
class DropMetrics:
    """Every metric of one landing (SI units, times in seconds from release unless noted)."""

    touchdown_time: float  # analytic free fall [s]
    touchdown_velocity: float  # speed at touchdown [m/s]
    inverted: bool  # the chassis stopped moving down within the run
    inversion_time: float  # standstill (inversion point), from release [s]
    deceleration_time: float  # touchdown to inversion [s]
    Y_d: float  # deceleration space y_I - y_S [m]
    D: float  # effective drop y_0 - y_S = H + Y_d [m]
    E_d: float  # Eq 28: F_y dy_G integrated from touchdown to the inversion point [J]
    theoretical_best: float  # Eq 30: v^2 / (2 Y_d) [m/s^2]
    best_possible_deceleration: float  # v^2 / (2 Y_available): depends on the drop only
    peak_deceleration: float  # max y_G'' over the whole run [m/s^2]
    peak_deceleration_stroke: float  # max y_G'' from touchdown to the inversion point
    peak_specific_force: float  # max (y_G'' + g) over the run (the accelerometer) [m/s^2]
    peak_over_best: float  # peak_deceleration / best_possible_deceleration
    eta_E_eff: float  # theoretical_best / peak_deceleration_stroke
    eps_peak_vs_theoretical: float  # Eq 34 against the theoretical best
    eps_eta_vs_theoretical: float  # Eq 34 against eta = 1
    rebound_height: float  # max chassis rise above y_S after the inversion point [m]
    lifted_off: bool  # the foot left the ground after the inversion point
    bottomed_out: bool  # the leg passed its full stroke (the end stop acted)
    bottom_out_time: float  # since touchdown, nan if never [s]
    crashed: bool  # the chassis (hinge) reached the ground
    max_deflection: float  # max leg deflection varphi [rad]
    peak_ground_force: float  # [N]
    dissipated_hinge: float  # [J]
    dissipated_ground: float
    dissipated_friction: float
    dissipated_end_stop: float
    dissipated_ratchet: float
    energy_initial: float  # energy at touchdown = at release (free fall conserves it) [J]
    energy_final: float  # kinetic + potential + elastic at the end [J]
    energy_balance_error: float  # |final + dissipated - initial| [J]
    duration: float  # simulated time after touchdown [s]

    def to_dict(self) -> dict[str, float | bool]:
        return asdict(self)


#: The metrics in DropMetrics' field order (the columns of :func:`metrics_batch`'s output).
METRIC_NAMES: tuple[str, ...] = tuple(f.name for f in fields(DropMetrics))
#: Those that are flags (0 or 1 in the batch output, bool in DropMetrics).
BOOL_METRICS: frozenset[str] = frozenset(
    f.name for f in fields(DropMetrics) if f.type in ("bool", bool)
)
N_METRICS = len(METRIC_NAMES)

# the per-lander constants of a drop that the metrics need (columns of drop_constants' rows)
C_TOUCHDOWN_TIME = 0  # [s]
C_TOUCHDOWN_SPEED = 1  # [m/s]
C_BEST_POSSIBLE = 2  # v^2 / (2 Y_available) [m/s^2]
C_DROP_HEIGHT = 3  # effective drop height H [m]
C_AVAILABLE_STROKE = 4  # [m]
N_DROP_CONSTANTS = 5


def drop_constants(params: LanderParams) -> np.ndarray:
    """The row of per-drop constants :func:`metrics_batch` takes for a lander with ``params``."""
    row = np.zeros(N_DROP_CONSTANTS)
    row[C_TOUCHDOWN_TIME] = params.touchdown_time_s
    row[C_TOUCHDOWN_SPEED] = params.touchdown_speed_m_s
    row[C_BEST_POSSIBLE] = params.best_possible_deceleration_m_s2
    row[C_DROP_HEIGHT] = params.effective_drop_height_m
    row[C_AVAILABLE_STROKE] = params.available_stroke_m
    return row


@nb.njit(inline="always", nogil=True, error_model="numpy")
def metrics_row(a, y_touchdown, constants, energy0, energy_now, o):
    """Every DropMetrics field of one lander into ``o`` (N_METRICS,), in field order, from its
    accumulator row ``a``, its chassis height at touchdown, its drop ``constants`` row and its
    energies at touchdown and now [J]. Flags are 0 or 1."""
    nan = math.nan
    t_td = constants[C_TOUCHDOWN_TIME]
    v = constants[C_TOUCHDOWN_SPEED]
    best = constants[C_BEST_POSSIBLE]
    inverted = a[K.A_INVERTED] != 0.0
    y_s = a[K.A_Y_INV] if inverted else a[K.A_Y_MIN]  # the lowest point y_S
    y_d = y_touchdown - y_s
    t_inv = a[K.A_T_INV] if inverted else nan
    theoretical = v * v / (2.0 * y_d) if y_d > 0.0 else nan
    peak_stroke = a[K.A_PEAK_DEC_STROKE]
    eta = theoretical / peak_stroke if peak_stroke > 0.0 else nan
    peak = a[K.A_PEAK_DEC]
    dissipated = (a[K.A_W_HINGE] + a[K.A_W_GROUND] + a[K.A_W_FRICTION] + a[K.A_W_STOP]
                  + a[K.A_W_RATCHET])
    rebound = a[K.A_Y_MAX_POST] - y_s if inverted else 0.0
    o[0] = t_td  # touchdown_time
    o[1] = v  # touchdown_velocity
    o[2] = 1.0 if inverted else 0.0  # inverted
    o[3] = t_td + t_inv  # inversion_time
    o[4] = t_inv  # deceleration_time
    o[5] = y_d  # Y_d
    o[6] = constants[C_DROP_HEIGHT] + y_d  # D
    o[7] = a[K.A_ED]  # E_d
    o[8] = theoretical  # theoretical_best
    o[9] = best  # best_possible_deceleration
    o[10] = peak  # peak_deceleration
    o[11] = peak_stroke  # peak_deceleration_stroke
    o[12] = a[K.A_PEAK_SF]  # peak_specific_force
    o[13] = peak / best if best > 0.0 else nan  # peak_over_best
    o[14] = eta  # eta_E_eff
    o[15] = (peak_stroke - theoretical) / theoretical if theoretical > 0.0 else nan
    o[16] = eta - 1.0  # eps_eta_vs_theoretical
    o[17] = 0.0 if 0.0 > rebound else rebound  # rebound_height (as max(rebound, 0))
    o[18] = 1.0 if a[K.A_LIFTOFF] != 0.0 else 0.0  # lifted_off
    bottomed = a[K.A_BOTTOMED] != 0.0
    o[19] = 1.0 if bottomed else 0.0  # bottomed_out
    o[20] = a[K.A_T_BOTTOM] if bottomed else nan  # bottom_out_time
    o[21] = 1.0 if a[K.A_CRASHED] != 0.0 else 0.0  # crashed
    o[22] = a[K.A_PHI_MAX]  # max_deflection
    o[23] = a[K.A_PEAK_FN]  # peak_ground_force
    o[24] = a[K.A_W_HINGE]
    o[25] = a[K.A_W_GROUND]
    o[26] = a[K.A_W_FRICTION]
    o[27] = a[K.A_W_STOP]
    o[28] = a[K.A_W_RATCHET]
    o[29] = energy0  # energy_initial
    o[30] = energy_now  # energy_final
    o[31] = abs(energy_now + dissipated - energy0)  # energy_balance_error
    o[32] = a[K.A_T]  # duration


@nb.njit(cache=True, nogil=True, error_model="numpy")
def metrics_batch(acc, y_touchdown, constants, energy0, energy_now, out):
    """:func:`metrics_row` of k landers: row r of ``out`` (k, N_METRICS) from row r of ``acc``
    (k, N_ACC), ``y_touchdown`` (k,), ``constants`` (k, N_DROP_CONSTANTS), ``energy0`` and
    ``energy_now`` (k,) [J]."""
    for r in range(acc.shape[0]):
        metrics_row(acc[r], y_touchdown[r], constants[r], energy0[r], energy_now[r], out[r])


def metrics_from_acc(
    params: LanderParams,
    acc: np.ndarray,
    state0: np.ndarray,
    energy0: float,
    energy_now: float,
) -> DropMetrics:
    """Build :class:`DropMetrics` from one lander's accumulator row (see :func:`metrics_batch`)."""
    out = np.empty((1, N_METRICS))
    metrics_batch(np.ascontiguousarray(acc, dtype=np.float64)[None, :],
                  np.array([float(state0[0])]), drop_constants(params)[None, :],
                  np.array([float(energy0)]), np.array([float(energy_now)]), out)
    return DropMetrics(**{
        name: bool(x) if name in BOOL_METRICS else float(x)
        for name, x in zip(METRIC_NAMES, out[0].tolist())
    })
