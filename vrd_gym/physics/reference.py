"""A tight-tolerance reference solution of the same model with scipy's ``solve_ivp``.

It integrates the continuous equations of motion (the same forces as the kernel, through the
kernel's compiled force function) with an adaptive Dormand-Prince 8(5,3) scheme, with the
dissipated energies and E_d carried as extra states and the inversion point located by an event.
Friction is the continuous regularised Coulomb law ``-mu F_n sat(x_P' / v_tol)`` that the kernel
applies implicitly. The ratchet (an impulsive constraint) is not part of the reference.

Used by the tests and by ``experiments.bench_physics`` to validate and time the integrator.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.integrate import solve_ivp

from ..params import LanderParams
from . import kernel as K
from .metrics import DropMetrics
from .model import TableSet, initial_state, pack

__all__ = ["ReferenceResult", "reference_drop"]


class ReferenceResult:
    """The reference trajectory (dense) and its metrics."""

    def __init__(self, params, metrics, time, states, acceleration, nfev):
        self.params: LanderParams = params
        self.metrics: DropMetrics = metrics
        self.time: np.ndarray = time  # from touchdown [s]
        self.states: np.ndarray = states  # (T, 4): y, y', varphi, varphi'
        self.acceleration: np.ndarray = acceleration  # y_G'' [m/s^2]
        self.nfev: int = nfev


def _rhs_factory(row: np.ndarray, tables: np.ndarray, c_hinge: float):
    p = row
    s = p[K.P_S]
    mu = p[K.P_MU]
    vtol = p[K.P_VTOL]
    kgd = p[K.P_KGD]
    kend = p[K.P_KEND]
    forces = K._forces

    def rhs(t, x):
        y, vy, phi, vphi = x[0], x[1], x[2], x[3]
        mt, m12, m22, qy, qphi, c11, c12, c22, fk, cg, ks, cs, yp, over, jy, sth, cth = forces(
            y, vy, phi, vphi, c_hinge, p, tables
        )
        vyp = vy + jy * vphi
        fn = fk - cg * vyp
        jx = -s * sth
        vxp = jx * vphi
        ft = -mu * fn * max(-1.0, min(1.0, vxp / vtol)) if fn > 0.0 else 0.0
        qy_t = qy - (c11 * vy + c12 * vphi)
        qphi_t = qphi - (c12 * vy + c22 * vphi) + jx * ft
        det = mt * m22 - m12 * m12
        ay = (m22 * qy_t - m12 * qphi_t) / det
        aphi = (mt * qphi_t - m12 * qy_t) / det
        w_hinge = c_hinge * vphi * vphi
        w_stop = (ks + cs * vphi - kend * over) * vphi if over > 0.0 else 0.0
        w_ground = -(fn - kgd * (-yp)) * vyp if yp < 0.0 else 0.0
        w_fric = -ft * vxp
        e_d = -fn * vy
        return [vy, ay, vphi, aphi, w_hinge, w_ground, w_fric, w_stop, e_d]

    return rhs


def reference_drop(
    params: LanderParams | None = None,
    *,
    duration_s: float = 1.0,
    rtol: float = 1e-10,
    atol: float = 1e-12,
    sample_dt: float = 2e-6,
) -> ReferenceResult:
    """Solve one passive drop of ``params`` with ``solve_ivp`` and compute its metrics."""
    from .metrics import metrics_from_acc  # noqa: PLC0415 (same layer, avoids a cycle)

    params = LanderParams() if params is None else params
    tables = TableSet()
    row = pack(params, tables)
    c_hinge = params.effective_hinge_damping
    rhs = _rhs_factory(row, tables.array, c_hinge)
    x0 = np.concatenate([initial_state(params), np.zeros(5)])

    def inversion(t, x):
        return x[1]

    inversion.direction = 1.0
    sol = solve_ivp(
        rhs,
        (0.0, duration_s),
        x0,
        method="DOP853",
        rtol=rtol,
        atol=atol,
        dense_output=True,
        events=inversion,
    )
    if sol.status < 0:
        raise RuntimeError(f"reference solver failed: {sol.message}")
    t = np.arange(0.0, duration_s, sample_dt)
    x = sol.sol(t)
    states = np.ascontiguousarray(x[:4].T)
    # accelerations of the continuous model at the samples (friction included)
    acc = np.array([rhs(ti, xi)[1] for ti, xi in zip(t, x.T)]) if params.ground_friction > 0 else None
    if acc is None:
        out = np.empty((t.size, 3))
        rows = np.broadcast_to(row, (t.size, row.size)).copy()
        K.accelerations_batch(states, rows, tables.array, np.full(t.size, c_hinge), out)
        acc = out[:, 0]

    # metrics through the same builder as the kernel, from an equivalent accumulator row
    a = np.zeros(K.N_ACC)
    a[K.A_T] = duration_s
    a[K.A_PEAK_DEC] = acc.max()
    a[K.A_PEAK_SF] = acc.max() + params.gravity_m_s2
    a[K.A_Y_MIN] = states[:, 0].min()
    a[K.A_PHI_MAX] = states[:, 2].max()
    a[K.A_BOTTOMED] = float(a[K.A_PHI_MAX] > params.stroke_angle_rad)
    a[K.A_T_BOTTOM] = -1.0
    a[K.A_CRASHED] = float(a[K.A_Y_MIN] <= 0.0)
    a[K.A_W_HINGE], a[K.A_W_GROUND], a[K.A_W_FRICTION], a[K.A_W_STOP] = sol.y[4:8, -1]
    if sol.t_events[0].size:
        t_inv = float(sol.t_events[0][0])
        x_inv = sol.y_events[0][0]
        a[K.A_INVERTED] = 1.0
        a[K.A_T_INV] = t_inv
        a[K.A_Y_INV] = x_inv[0]
        a[K.A_ED] = x_inv[8]
        before = t <= t_inv
        a[K.A_PEAK_DEC_STROKE] = acc[before].max()
        a[K.A_Y_MAX_POST] = max(states[~before, 0].max(initial=-math.inf), x_inv[0])
        yp_after = states[~before, 0] + params.leg_length_m * np.sin(
            params.rest_angle_rad + states[~before, 2]
        )
        a[K.A_LIFTOFF] = float(np.any(yp_after > 0.0))
    else:
        a[K.A_PEAK_DEC_STROKE] = acc.max()
    over = np.flatnonzero(states[:, 2] > params.stroke_angle_rad)
    if over.size:
        a[K.A_T_BOTTOM] = t[over[0]]
    a[K.A_PEAK_FN] = np.nan

    e_out = np.empty((2, 3))
    two = np.stack([initial_state(params), sol.y[:4, -1]])
    K.energy_batch(two, np.stack([row, row]), tables.array, np.full(2, c_hinge), 0.0, e_out)
    e0, e1 = e_out.sum(1)
    metrics = metrics_from_acc(params, a, initial_state(params), float(e0), float(e1))
    return ReferenceResult(params, metrics, t, states, acc, sol.nfev)
