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
from enum import auto
from typing import Any

import numba as nb
import numpy as np

from ..params import LanderParams
from . import kernel, layout
from .jit import INLINE, cached_njit
from .kernel import Acc, State
from .layout import Layout, layout_of, legacy_names

__all__ = [
    "BOOL_METRICS",
    "METRIC_NAMES",
    "DropConst",
    "DropMetrics",
    "Metric",
    "dissipated",
    "drop_constants",
    "metrics_batch",
    "metrics_from_acc",
    "metrics_row",
    "peak_over_best",
    "rebound_height",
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
#: The layout of a metrics row: one member per DropMetrics field, named and numbered as the
#: fields are declared (generated from them, so the two cannot drift apart).
Metric = layout_of("Metric", METRIC_NAMES)
N_METRICS = len(Metric)


class DropConst(Layout):
    """The per-lander constants of a drop that the metrics need (:func:`drop_constants`)."""

    TOUCHDOWN_TIME = auto()  # [s]
    TOUCHDOWN_SPEED = auto()  # [m/s]
    BEST_POSSIBLE = auto()  # v^2 / (2 Y_available) [m/s^2]
    DROP_HEIGHT = auto()  # effective drop height H [m]
    AVAILABLE_STROKE = auto()  # [m]


N_DROP_CONSTANTS = len(DropConst)
_LEGACY = legacy_names("C_", DropConst)


def __getattr__(name: str) -> Any:
    """The flat names the layout replaced (``C_BEST_POSSIBLE`` is ``DropConst.BEST_POSSIBLE``)."""
    try:
        return _LEGACY[name]
    except KeyError:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}") from None


def drop_constants(params: LanderParams) -> np.ndarray:
    """The row of per-drop constants :func:`metrics_batch` takes for a lander with ``params``."""
    row = np.zeros(N_DROP_CONSTANTS)
    row[DropConst.TOUCHDOWN_TIME] = params.touchdown_time_s
    row[DropConst.TOUCHDOWN_SPEED] = params.touchdown_speed_m_s
    row[DropConst.BEST_POSSIBLE] = params.best_possible_deceleration_m_s2
    row[DropConst.DROP_HEIGHT] = params.effective_drop_height_m
    row[DropConst.AVAILABLE_STROKE] = params.available_stroke_m
    return row


# ------------------------------------------------ metrics the environment also reads --
# (scalars in: the environment's step loop calls them without taking row views)
@nb.njit(**INLINE)
def peak_over_best(peak_deceleration, best):
    """``peak_over_best``: the peak deceleration over the best possible one [m/s^2 / m/s^2]."""
    return peak_deceleration / best if best > 0.0 else math.nan


@nb.njit(**INLINE)
def rebound_height(inverted, y_max_post, y_inv):
    """``rebound_height``: the highest chassis height after the inversion point above y_S
    (``y_inv``), 0 before the inversion [m]."""
    rebound = y_max_post - y_inv if inverted else 0.0
    return 0.0 if 0.0 > rebound else rebound  # (as max(rebound, 0), NaN kept)


@nb.njit(**INLINE)
def dissipated(a):
    """Energy dissipated so far by every dissipative element [J] (the ledger's sum)."""
    return (a[Acc.W_HINGE] + a[Acc.W_GROUND] + a[Acc.W_FRICTION] + a[Acc.W_STOP]
            + a[Acc.W_RATCHET])


@nb.njit(**INLINE)
def metrics_row(a, y_touchdown, constants, energy0, energy_now, o):
    """Every DropMetrics field of one lander into ``o`` (N_METRICS,), by name (:data:`Metric`),
    from its accumulator row ``a``, its chassis height at touchdown, its drop ``constants`` row
    and its energies at touchdown and now [J]. Flags are 0 or 1."""
    nan = math.nan
    t_td = constants[DropConst.TOUCHDOWN_TIME]
    v = constants[DropConst.TOUCHDOWN_SPEED]
    inverted = a[Acc.INVERTED] != 0.0
    y_s = a[Acc.Y_INV] if inverted else a[Acc.Y_MIN]  # the lowest point y_S
    y_d = y_touchdown - y_s
    t_inv = a[Acc.T_INV] if inverted else nan
    theoretical = v * v / (2.0 * y_d) if y_d > 0.0 else nan
    peak_stroke = a[Acc.PEAK_DEC_STROKE]
    eta = theoretical / peak_stroke if peak_stroke > 0.0 else nan
    bottomed = a[Acc.BOTTOMED] != 0.0
    o[Metric.touchdown_time] = t_td
    o[Metric.touchdown_velocity] = v
    o[Metric.inverted] = 1.0 if inverted else 0.0
    o[Metric.inversion_time] = t_td + t_inv
    o[Metric.deceleration_time] = t_inv
    o[Metric.Y_d] = y_d
    o[Metric.D] = constants[DropConst.DROP_HEIGHT] + y_d
    o[Metric.E_d] = a[Acc.ED]
    o[Metric.theoretical_best] = theoretical
    o[Metric.best_possible_deceleration] = constants[DropConst.BEST_POSSIBLE]
    o[Metric.peak_deceleration] = a[Acc.PEAK_DEC]
    o[Metric.peak_deceleration_stroke] = peak_stroke
    o[Metric.peak_specific_force] = a[Acc.PEAK_SF]
    o[Metric.peak_over_best] = peak_over_best(a[Acc.PEAK_DEC], constants[DropConst.BEST_POSSIBLE])
    o[Metric.eta_E_eff] = eta
    o[Metric.eps_peak_vs_theoretical] = ((peak_stroke - theoretical) / theoretical
                                         if theoretical > 0.0 else nan)
    o[Metric.eps_eta_vs_theoretical] = eta - 1.0
    o[Metric.rebound_height] = rebound_height(inverted, a[Acc.Y_MAX_POST], y_s)
    o[Metric.lifted_off] = 1.0 if a[Acc.LIFTOFF] != 0.0 else 0.0
    o[Metric.bottomed_out] = 1.0 if bottomed else 0.0
    o[Metric.bottom_out_time] = a[Acc.T_BOTTOM] if bottomed else nan
    o[Metric.crashed] = 1.0 if a[Acc.CRASHED] != 0.0 else 0.0
    o[Metric.max_deflection] = a[Acc.PHI_MAX]
    o[Metric.peak_ground_force] = a[Acc.PEAK_FN]
    o[Metric.dissipated_hinge] = a[Acc.W_HINGE]
    o[Metric.dissipated_ground] = a[Acc.W_GROUND]
    o[Metric.dissipated_friction] = a[Acc.W_FRICTION]
    o[Metric.dissipated_end_stop] = a[Acc.W_STOP]
    o[Metric.dissipated_ratchet] = a[Acc.W_RATCHET]
    o[Metric.energy_initial] = energy0
    o[Metric.energy_final] = energy_now
    o[Metric.energy_balance_error] = abs(energy_now + dissipated(a) - energy0)
    o[Metric.duration] = a[Acc.T]


@cached_njit(layout, kernel)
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
                  np.array([float(state0[State.Y])]), drop_constants(params)[None, :],
                  np.array([float(energy0)]), np.array([float(energy_now)]), out)
    values: dict[str, Any] = {  # each field's float or bool
        name: bool(x) if name in BOOL_METRICS else float(x)
        for name, x in zip(METRIC_NAMES, out[0].tolist(), strict=True)
    }
    return DropMetrics(**values)
