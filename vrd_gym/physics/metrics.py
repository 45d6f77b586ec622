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
from dataclasses import asdict, dataclass

import numpy as np

from ..params import LanderParams
from . import kernel as K

__all__ = ["DropMetrics", "metrics_from_acc"]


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


def metrics_from_acc(
    params: LanderParams,
    acc: np.ndarray,
    state0: np.ndarray,
    energy0: float,
    energy_now: float,
) -> DropMetrics:
    """Build :class:`DropMetrics` from one lander's accumulator row."""
    v = params.touchdown_speed_m_s
    t_td = params.touchdown_time_s
    inverted = bool(acc[K.A_INVERTED])
    y_td = float(state0[0])
    y_s = float(acc[K.A_Y_INV]) if inverted else float(acc[K.A_Y_MIN])
    y_d = y_td - y_s
    t_inv = float(acc[K.A_T_INV]) if inverted else math.nan
    theoretical = v * v / (2.0 * y_d) if y_d > 0.0 else math.nan
    peak_stroke = float(acc[K.A_PEAK_DEC_STROKE])
    eta = theoretical / peak_stroke if peak_stroke > 0.0 else math.nan
    best = params.best_possible_deceleration_m_s2
    peak = float(acc[K.A_PEAK_DEC])
    dissipated = float(
        acc[K.A_W_HINGE] + acc[K.A_W_GROUND] + acc[K.A_W_FRICTION] + acc[K.A_W_STOP]
        + acc[K.A_W_RATCHET]
    )
    rebound = float(acc[K.A_Y_MAX_POST]) - y_s if inverted else 0.0
    return DropMetrics(
        touchdown_time=t_td,
        touchdown_velocity=v,
        inverted=inverted,
        inversion_time=t_td + t_inv,
        deceleration_time=t_inv,
        Y_d=y_d,
        D=params.effective_drop_height_m + y_d,
        E_d=float(acc[K.A_ED]),
        theoretical_best=theoretical,
        best_possible_deceleration=best,
        peak_deceleration=peak,
        peak_deceleration_stroke=peak_stroke,
        peak_specific_force=float(acc[K.A_PEAK_SF]),
        peak_over_best=peak / best if best > 0.0 else math.nan,
        eta_E_eff=eta,
        eps_peak_vs_theoretical=(peak_stroke - theoretical) / theoretical if theoretical > 0 else math.nan,
        eps_eta_vs_theoretical=eta - 1.0,
        rebound_height=max(rebound, 0.0),
        lifted_off=bool(acc[K.A_LIFTOFF]),
        bottomed_out=bool(acc[K.A_BOTTOMED]),
        bottom_out_time=float(acc[K.A_T_BOTTOM]) if acc[K.A_BOTTOMED] else math.nan,
        crashed=bool(acc[K.A_CRASHED]),
        max_deflection=float(acc[K.A_PHI_MAX]),
        peak_ground_force=float(acc[K.A_PEAK_FN]),
        dissipated_hinge=float(acc[K.A_W_HINGE]),
        dissipated_ground=float(acc[K.A_W_GROUND]),
        dissipated_friction=float(acc[K.A_W_FRICTION]),
        dissipated_end_stop=float(acc[K.A_W_STOP]),
        dissipated_ratchet=float(acc[K.A_W_RATCHET]),
        energy_initial=energy0,
        energy_final=energy_now,
        energy_balance_error=abs(energy_now + dissipated - energy0),
        duration=float(acc[K.A_T]),
    )
