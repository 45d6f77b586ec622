"""A tight-tolerance reference solution of the planar model with scipy's ``solve_ivp``.

The continuous equations of motion (the kernel's compiled force functions, docs/planar_model.md
§4-5) are integrated with DOP853 at rtol 1e-10; the dissipated energies and E_d are carried as
extra states and the inversion point is located by an event. Friction is the continuous
regularised Coulomb law ``-mu N u / max(|u|, v_tol)`` (2D at feet 2-3) that the kernel applies
implicitly; the plastic soil's dents grow while the feet press into them. The ratchets
(impulsive constraints) are not part of the reference. Used by the tests and by
``experiments.bench_physics``.
"""

from __future__ import annotations

import numpy as np
from scipy.integrate import solve_ivp

from ..params_planar import PlanarLanderParams
from . import planar_kernel as PK
from .model import TableSet
from .planar_metrics import (
    SETTLE_HOLD_S,
    PlanarMetrics,
    landing_constants,
    metrics_array,
    metrics_from_row,
)
from .planar_model import controls_row, initial_acc, pack_planar, touchdown

__all__ = ["PlanarReference", "reference_landing"]


class PlanarReference:
    """The reference trajectory (sampled) and its metrics."""

    def __init__(self, params, metrics, time, states, acceleration, nfev):
        self.params: PlanarLanderParams = params
        self.metrics: PlanarMetrics = metrics
        self.time: np.ndarray = time  # since touchdown [s]
        self.states: np.ndarray = states  # (T, N_STATE)
        self.acceleration: np.ndarray = acceleration  # the payload's n . C'' [m/s^2]
        self.nfev: int = nfev


def reference_landing(
    params: PlanarLanderParams | None = None,
    *,
    duration_s: float = 1.0,
    rtol: float = 1e-10,
    atol: float = 1e-12,
    sample_dt: float = 5e-6,
    metrics: bool = True,
) -> PlanarReference:
    """Solve one passive planar landing with ``solve_ivp`` and compute its metrics (sampled
    every ``sample_dt`` seconds; ``metrics=False`` skips them, for timing the solver alone)."""
    params = PlanarLanderParams() if params is None else params
    tables = TableSet()
    row = pack_planar(params, tables)
    c = params.leg.effective_hinge_damping
    tab = tables.array
    td = touchdown(params)
    x0 = np.zeros(PK.N_REF)
    x0[: PK.N_STATE] = td.state
    dxdt = np.empty(PK.N_REF)
    extra = np.empty(len(PK.REF_OUT))
    h = params.chassis_com_height_m
    sa, ca = row[PK.PAR.SLOPE_SIN], row[PK.PAR.SLOPE_COS]

    def rhs(t, x):
        PK.reference_rhs(x, row, tab, c, c, dxdt, extra)
        return dxdt.copy()

    def inversion(t, x):  # the payload's normal velocity turns away from the ground
        cp, sp = np.cos(x[PK.STATE.PITCH]), np.sin(x[PK.STATE.PITCH])
        vp = x[PK.STATE.VPITCH]
        return sa * (x[PK.STATE.VX] - h * vp * cp) + ca * (x[PK.STATE.VY] - h * vp * sp)

    inversion.direction = 1.0  # type: ignore[attr-defined]  # solve_ivp reads it off the event
    sol = solve_ivp(rhs, (0.0, duration_s), x0, method="DOP853", rtol=rtol, atol=atol,
                    dense_output=metrics, events=inversion)
    if sol.status < 0:
        raise RuntimeError(f"reference solver failed: {sol.message}")
    if not metrics:
        return PlanarReference(params, None, None, None, None, sol.nfev)
    t = np.arange(0.0, duration_s, sample_dt)
    xs = np.ascontiguousarray(sol.sol(t).T)
    xs[-1] = sol.y[:, -1] if t[-1] == sol.t[-1] else xs[-1]
    samples = np.empty((t.size, len(PK.REF_OUT)))
    PK.reference_samples(xs, row, tab, c, c, samples)
    states = np.ascontiguousarray(xs[:, : PK.N_STATE])
    rows = np.broadcast_to(row, (t.size, row.size)).copy()
    obs = np.empty((t.size, PK.N_OBS))
    PK.geometry_batch(states, rows, obs)
    # an accumulator row with the kernel's definitions, from the samples
    A = PK.ACC
    a = initial_acc(params, td.state, tab, row)
    end = sol.y[:, -1]
    a[A.T] = duration_s
    acc_n = samples[:, PK.REF_OUT.ACC_N]
    a[A.PEAK_DEC] = acc_n.max()
    a[A.PEAK_ACC_MAG] = samples[:, PK.REF_OUT.ACC_MAG].max()
    a[A.PEAK_FN] = samples[:, PK.REF_OUT.FN_MAX].max()
    for acc_name, ref_name in (("W_HINGE", "W_HINGE"), ("W_GROUND", "W_GROUND"),
                               ("W_FRICTION", "W_FRICTION"), ("W_STOP", "W_STOP"),
                               ("W_BODY", "W_BODY")):
        a[A[acc_name]] = end[PK.REF[ref_name]]
    n_c = obs[:, PK.OBS.NC]
    a[A.N_MIN] = n_c.min()
    phi1 = states[:, PK.STATE.PHI1]
    phi2 = states[:, PK.STATE.PHI23]
    a[A.PHI1_MAX] = max(0.0, phi1.max())
    a[A.PHI23_MAX] = max(0.0, phi2.max())
    stroke = params.leg.stroke_angle_rad
    for phi, flag, when in ((phi1, A.BOTTOMED1, A.T_BOTTOM1), (phi2, A.BOTTOMED23, A.T_BOTTOM23)):
        over = np.flatnonzero(phi > stroke)
        a[flag] = float(over.size > 0)
        a[when] = t[over[0]] if over.size else -1.0
    crash = np.flatnonzero(obs[:, PK.OBS.DMIN] <= 0.0)
    a[A.CRASHED] = float(crash.size > 0)
    a[A.T_CRASH] = t[crash[0]] if crash.size else -1.0
    a[A.PITCH_MAX] = np.abs(states[:, PK.STATE.PITCH]).max()
    a[A.PITCH_RATE_MAX] = np.abs(states[:, PK.STATE.VPITCH]).max()
    margin = obs[:, PK.OBS.MARGIN]
    a[A.MARGIN_MIN] = margin.min()
    on_ground = (obs[1:, PK.OBS.D1] < 0.0) | (obs[1:, PK.OBS.D2] < 0.0)
    tips = np.flatnonzero(on_ground & (margin[1:] < 0.0) & (margin[1:] < margin[:-1]))
    a[A.TIPPED] = float(tips.size > 0)
    a[A.T_TIP] = t[1 + tips[0]] if tips.size else -1.0
    unsettled = np.flatnonzero((obs[:, PK.OBS.SPEED] >= params.settle_speed_m_s)
                               | (np.abs(states[:, PK.STATE.VPITCH])
                                  >= params.settle_pitch_rate_rad_s))
    a[A.T_UNSETTLED] = t[unsettled[-1]] if unsettled.size else 0.0
    if unsettled.size and t[unsettled[-1]] >= t[-1] - SETTLE_HOLD_S:
        a[A.T_UNSETTLED] = duration_s
    if sol.t_events[0].size:
        t_inv = float(sol.t_events[0][0])
        x_inv = sol.y_events[0][0]
        obs_inv = np.empty((1, PK.N_OBS))
        PK.geometry_batch(x_inv[None, : PK.N_STATE].copy(), row[None, :], obs_inv)
        a[A.INVERTED] = 1.0
        a[A.T_INV] = t_inv
        a[A.N_INV] = obs_inv[0, PK.OBS.NC]
        a[A.ED] = x_inv[PK.REF.ED]
        before = t <= t_inv
        a[A.PEAK_DEC_STROKE] = acc_n[before].max()
        a[A.N_MAX_POST] = max(n_c[~before].max(initial=-np.inf), obs_inv[0, PK.OBS.NC])
        a[A.LIFTOFF] = float(np.any((obs[~before, PK.OBS.D1] > 0.0)
                                    | (obs[~before, PK.OBS.D2] > 0.0)))
    else:
        a[A.PEAK_DEC_STROKE] = acc_n.max()
        a[A.ED] = end[PK.REF.ED]
    controls = controls_row(c, c, False, False)[None, :]
    e = np.empty((2, 4))
    two = np.stack([td.state, end[: PK.N_STATE]])
    PK.energy_batch(two, np.stack([row, row]), tab, np.repeat(controls, 2, 0), 0.0, e)
    final_obs = np.empty((1, PK.N_OBS))
    PK.geometry_batch(end[None, : PK.N_STATE].copy(), row[None, :], final_obs)
    const = landing_constants(params, td.state, row, td.time_from_release_s)
    m = metrics_array(a[None, :], const[None, :], np.array([e[0, :3].sum()]),
                      np.array([e[1, :3].sum()]), np.array([e[1, 3]]), final_obs,
                      end[None, : PK.N_STATE])
    return PlanarReference(params, metrics_from_row(m[0]), t, states, acc_n, sol.nfev)
