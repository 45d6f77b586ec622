"""A tight-tolerance reference solution of the same model with scipy's ``solve_ivp``.

It integrates the continuous equations of motion with an adaptive Dormand-Prince 8(5,3) scheme,
with the dissipated energies and E_d carried as extra states and the inversion point located by an
event. The ratchet (an impulsive constraint) is not part of the reference.

What it shares with the kernel, and what it does not: the model itself is shared. The forces come
from the kernel's compiled force function and the constitutive laws of :mod:`.laws` (friction is
``laws.coulomb_friction`` in its continuous limit, ``-mu F_n sat(x_P' / v_tol)``, which the kernel
applies implicitly), so the reference checks the integrator, not the laws (the exact-mechanics
tests and the MuJoCo cross-validation, which writes its forces itself, check those). Everything
the integrator does is independent here: the time stepping, the half-step velocities, the implicit
damping and friction, the inversion point (an event instead of a sign change), the energy ledger
(each dissipated power integrated as an ODE state, written from the forces instead of the kernel's
mean-velocity work) and the metrics' extremes (from dense samples).

Used by the tests and by ``experiments.bench_physics`` to validate and time the integrator.
"""

from __future__ import annotations

import math
from enum import auto

import numpy as np
from scipy.integrate import solve_ivp

from ..params import LanderParams
from . import kernel as K
from . import laws
from .kernel import Acc, Par, State
from .layout import Layout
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


class _X(Layout):
    """The reference's ODE state: the lander's state, then the integrated dissipated energies
    and E_d [J]."""

    Y = auto()
    VY = auto()
    PHI = auto()
    VPHI = auto()
    W_HINGE = auto()
    W_GROUND = auto()
    W_FRICTION = auto()
    W_STOP = auto()
    ED = auto()


_N_STATE = len(State)
if any(_X[m.name] != m for m in State):  # the ODE state starts with the lander's state
    raise RuntimeError("the reference's ODE state must start with the kernel's State layout")


def _rhs_factory(row: np.ndarray, tables: np.ndarray, c_hinge: float):
    p = row
    s = p[Par.S]
    mu = p[Par.MU]
    vtol = p[Par.VTOL]
    kgd = p[Par.KGD]
    kend = p[Par.KEND]
    forces = K.forces
    friction = laws.coulomb_friction.py_func
    normal_force = laws.ground_normal_force.py_func

    def rhs(t, x):
        y, vy, phi, vphi = x[_X.Y], x[_X.VY], x[_X.PHI], x[_X.VPHI]
        f, cth, sth = forces(y, vy, phi, vphi, c_hinge, p, tables)
        vyp = vy + f.jy * vphi
        fn = normal_force(f.fk, f.cg, vyp)
        jx = -s * sth
        vxp = jx * vphi
        ft = friction(mu * fn, vxp, vtol, 0.0)  # (the continuous law: no step)
        qy_t = f.qy - (f.c11 * vy + f.c12 * vphi)
        qphi_t = f.qphi - (f.c12 * vy + f.c22 * vphi) + jx * ft
        det = f.m11 * f.m22 - f.m12 * f.m12
        ay = (f.m22 * qy_t - f.m12 * qphi_t) / det
        aphi = (f.m11 * qphi_t - f.m12 * qy_t) / det
        w_hinge = c_hinge * vphi * vphi
        over = f.over
        w_stop = (f.ks + f.cs * vphi - kend * over) * vphi if over > 0.0 else 0.0
        yp = f.yp
        w_ground = -(fn - kgd * (-yp)) * vyp if yp < 0.0 else 0.0
        w_fric = -ft * vxp
        e_d = -fn * vy
        dx = np.empty(len(_X))
        dx[_X.Y] = vy
        dx[_X.VY] = ay
        dx[_X.PHI] = vphi
        dx[_X.VPHI] = aphi
        dx[_X.W_HINGE] = w_hinge
        dx[_X.W_GROUND] = w_ground
        dx[_X.W_FRICTION] = w_fric
        dx[_X.W_STOP] = w_stop
        dx[_X.ED] = e_d
        return dx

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
    x0 = np.zeros(len(_X))
    x0[:_N_STATE] = initial_state(params)

    def inversion(t, x):
        return x[_X.VY]

    inversion.direction = 1.0  # type: ignore[attr-defined]  # solve_ivp reads it off the event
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
    states = np.ascontiguousarray(x[:_N_STATE].T)
    y_s, phi_s = states[:, State.Y], states[:, State.PHI]
    # accelerations of the continuous model at the samples (friction included)
    if params.ground_friction > 0:
        acc = np.array([rhs(ti, xi)[_X.VY] for ti, xi in zip(t, x.T, strict=True)])
    else:
        out = np.empty((t.size, 3))
        rows = np.broadcast_to(row, (t.size, row.size)).copy()
        K.accelerations_batch(states, rows, tables.array, np.full(t.size, c_hinge), out)
        acc = out[:, 0]  # y''


    # metrics through the same builder as the kernel, from an equivalent accumulator row
    a = np.zeros(K.N_ACC)
    a[Acc.T] = duration_s
    a[Acc.PEAK_DEC] = acc.max()
    a[Acc.PEAK_SF] = acc.max() + params.gravity_m_s2
    a[Acc.Y_MIN] = y_s.min()
    a[Acc.PHI_MAX] = phi_s.max()
    a[Acc.BOTTOMED] = float(a[Acc.PHI_MAX] > params.stroke_angle_rad)
    a[Acc.T_BOTTOM] = -1.0
    a[Acc.CRASHED] = float(a[Acc.Y_MIN] <= 0.0)
    for name in ("W_HINGE", "W_GROUND", "W_FRICTION", "W_STOP"):
        a[Acc[name]] = sol.y[_X[name], -1]
    if sol.t_events[0].size:
        t_inv = float(sol.t_events[0][0])
        x_inv = sol.y_events[0][0]
        a[Acc.INVERTED] = 1.0
        a[Acc.T_INV] = t_inv
        a[Acc.Y_INV] = x_inv[_X.Y]
        a[Acc.ED] = x_inv[_X.ED]
        before = t <= t_inv
        a[Acc.PEAK_DEC_STROKE] = acc[before].max()
        a[Acc.Y_MAX_POST] = max(y_s[~before].max(initial=-math.inf), x_inv[_X.Y])
        yp_after = y_s[~before] + params.leg_length_m * np.sin(
            params.rest_angle_rad + phi_s[~before]
        )
        a[Acc.LIFTOFF] = float(np.any(yp_after > 0.0))
    else:
        a[Acc.PEAK_DEC_STROKE] = acc.max()
    over = np.flatnonzero(phi_s > params.stroke_angle_rad)
    if over.size:
        a[Acc.T_BOTTOM] = t[over[0]]
    a[Acc.PEAK_FN] = np.nan

    e_out = np.empty((2, len(K.Energy)))
    two = np.stack([initial_state(params), sol.y[:_N_STATE, -1]])
    K.energy_batch(two, np.stack([row, row]), tables.array, np.full(2, c_hinge), 0.0, e_out)
    e0, e1 = e_out.sum(1)
    metrics = metrics_from_acc(params, a, initial_state(params), float(e0), float(e1))
    return ReferenceResult(params, metrics, t, states, acc, sol.nfev)
