"""The compiled fixed-step integrator of the one-third lander (Sec 3.2; derivation in docs/model.md).

Generalised coordinates ``q = (y, varphi)``: ``y`` the hinge (chassis) height above the ground
[m], ``varphi`` the leg deflection from its rest angle [rad] (``theta = theta_0 + varphi``).
The equations of motion (Lagrange)::

    [ M_t            m_l a cos(th) ] [ y''   ]   [ -M_t g + F_n + m_l a sin(th) varphi'^2                ]
    [ m_l a cos(th)  J             ] [ phi'' ] = [ -m_l g a cos(th) - M_k - M_stop - c varphi' + tau_foot ]

with ``M_t = m/3 + m_l``, ``J = m_l a^2 + I_Q``, ``tau_foot = s (F_n cos th - F_t sin th)``.

The integrator is semi-implicit (symplectic) Euler: velocities are advanced with the forces of
the current state, positions with the new velocities. Started with a half kick, this is the
leapfrog (Stormer-Verlet) scheme with the velocity stored at half steps, second order for the
smooth conservative part. Coulomb friction is applied implicitly
within the step (closed form, so it never chatters), and the ratchet is an impulsive one-way
constraint ``varphi' >= 0``. The state lives in arrays of shape (N, 4) and every lander carries
its own parameter row, so the same code serves one lander and a batch of any size.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

__all__ = [
    "ACC",
    "N_ACC",
    "N_PARAMS",
    "PAR",
    "SPRING_CODES",
    "energy_batch",
    "step_batch",
]

# ---------------------------------------------------------------- parameter row layout --
P_MC = 0  # m/3, chassis mass per leg [kg]
P_ML = 1  # m_l [kg]
P_A = 2  # hinge to leg CoM [m]
P_JQ = 3  # leg inertia about its CoM [kg m^2]
P_S = 4  # leg length s [m]
P_TH0 = 5  # rest angle theta_0 [rad]
P_PHI_END = 6  # full-stroke deflection Delta beta [rad]
P_KGD = 7  # ground stiffness [N/m]
P_CGD = 8  # ground damping [N s/m]
P_MU = 9  # Coulomb friction coefficient
P_VTOL = 10  # friction velocity tolerance [m/s]
P_G = 11  # gravity [m/s^2]
P_SPRING = 12  # spring model code
P_M0 = 13  # preload torque M_0 [N m]
P_K = 14  # spring rate [N m/rad]
P_F = 15  # preload sharpness f [1/rad]
P_KEND = 16  # end-stop stiffness [N m/rad]
P_CEND = 17  # end-stop damping [N m s/rad]
P_TABLE = 18  # row of the drum-torque table
P_TABLE_DPHI = 19  # its node spacing [rad]
N_PARAMS = 20

PAR = {
    name[2:].lower(): value
    for name, value in dict(globals()).items()
    if name.startswith("P_") and isinstance(value, int)
}

SPRING_CODES = {
    "vrd": 0,
    "vrd-eq27": 1,
    "linear": 2,
    "preloaded": 3,
    "preloaded-zero-stiffness": 3,  # Eq 26 with k = 0
}

# ------------------------------------------------------------- accumulator row layout --
A_T = 0  # time since touchdown [s]
A_PEAK_DEC = 1  # max kinematic y_G'' over the run [m/s^2]
A_PEAK_DEC_STROKE = 2  # max y_G'' from touchdown to the inversion point
A_PEAK_SF = 3  # max specific force y_G'' + g (the payload accelerometer)
A_INVERTED = 4  # 1 once the chassis has stopped moving down
A_T_INV = 5  # time of the inversion point since touchdown
A_Y_INV = 6  # y_S: chassis height at the inversion point
A_ED = 7  # E_d of Eq 28 up to the inversion point [J]
A_W_HINGE = 8  # energy dissipated by the hinge damper [J]
A_W_GROUND = 9  # by the ground damper (and the no-pull clamp)
A_W_FRICTION = 10  # by Coulomb friction
A_W_STOP = 11  # by the end-stop damping
A_W_RATCHET = 12  # by ratchet impulses
A_PHI_MAX = 13  # max leg deflection
A_BOTTOMED = 14  # 1 once the leg has passed its full stroke
A_Y_MAX_POST = 15  # max chassis height after the inversion point
A_CRASHED = 16  # 1 once the chassis (hinge) reached the ground
A_ACC = 17  # y_G'' over the last substep
A_FN = 18  # ground normal force in the last substep [N]
A_NONFINITE = 19  # 1 if the state stopped being finite (the lander is then frozen)
A_Y_MIN = 20  # min chassis height
A_PEAK_FN = 21  # max ground normal force [N]
A_T_BOTTOM = 22  # time of the first bottom-out (since touchdown), -1 if none
A_LIFTOFF = 23  # 1 once the foot has left the ground after the inversion point
N_ACC = 24

ACC = {
    name[2:].lower(): value
    for name, value in dict(globals()).items()
    if name.startswith("A_") and isinstance(value, int)
}

_TWO_OVER_PI = 2.0 / math.pi

_jit = dict(nogil=True, cache=True, error_model="numpy")


@nb.njit(inline="always", **_jit)
def _arctan_torque(phi, m0, f):
    """(2/pi) M_0 arctan(f phi) of Eqs 26-27."""
    return _TWO_OVER_PI * m0 * math.atan(f * phi)


@nb.njit(**_jit)
def _arctan_preload(phi, m0, f):
    """(2/pi) M_0 arctan(f phi) of Eqs 26-27 and its integral from 0 (the potential)."""
    fp = f * phi
    at = math.atan(fp)
    torque = _TWO_OVER_PI * m0 * at
    pot = _TWO_OVER_PI * m0 * (phi * at - math.log1p(fp * fp) / (2.0 * f))
    return torque, pot


@nb.njit(inline="always", **_jit)
def _drum_excess(phi, p, tables):
    """The synthesised drum's torque above its preload M_0 at deflection phi > 0, and its integral.

    The same arithmetic as the kernel's inlined lookup, so both give identical torques.
    """
    row = int(p[P_TABLE])
    h = p[P_TABLE_DPHI]
    m0 = p[P_M0]
    n = tables.shape[2]
    x = phi * (1.0 / h)
    i = int(x)
    if i >= n - 1:  # beyond the stroke the drum holds its end torque (the end stop acts)
        last = tables[row, 0, n - 1] - m0
        return last, tables[row, 1, n - 1] + last * (phi - (n - 1) * h)
    w = x - i
    d0 = tables[row, 0, i]
    slope = tables[row, 0, i + 1] - d0
    dh = w * h
    return d0 - m0 + slope * w, tables[row, 1, i] + (d0 - m0) * dh + 0.5 * slope * w * dh


@nb.njit(inline="always", **_jit)
def spring_torque_only(phi, p, tables):
    """Restoring torque M_k(varphi) of the spring model (positive opposes compression)."""
    code = int(p[P_SPRING])
    k = p[P_K]
    if code == 2:  # (A) linear, Eq 25
        return k * phi
    if code == 3:  # (B)/(C) preloaded, Eq 26
        return _arctan_torque(phi, p[P_M0], p[P_F]) + k * phi
    if code == 1:  # (D) Eq 27 approximation
        if phi < 0.0:
            return k * phi
        return _arctan_torque(phi, p[P_M0], p[P_F]) + k * phi
    # (D) the synthesised drum: the preload engages as in Eq 26, then the drum's own torque
    t = _arctan_torque(phi, p[P_M0], p[P_F])
    if phi <= 0.0:
        return t
    d, _ = _drum_excess(phi, p, tables)
    return t + d


@nb.njit(**_jit)
def spring_torque(phi, p, tables):
    """Restoring torque M_k(varphi) of the spring model and its potential V_k(varphi)."""
    code = int(p[P_SPRING])
    k = p[P_K]
    if code == 2:
        return k * phi, 0.5 * k * phi * phi
    if code == 3:
        t, v = _arctan_preload(phi, p[P_M0], p[P_F])
        return t + k * phi, v + 0.5 * k * phi * phi
    if code == 1:
        if phi < 0.0:
            return k * phi, 0.5 * k * phi * phi
        t, v = _arctan_preload(phi, p[P_M0], p[P_F])
        return t + k * phi, v + 0.5 * k * phi * phi
    t, v = _arctan_preload(phi, p[P_M0], p[P_F])
    if phi <= 0.0:
        return t, v
    d, dv = _drum_excess(phi, p, tables)
    return t + d, v + dv


@nb.njit(inline="always", **_jit)
def _forces_scalar(y, vy, phi, vphi, cth, sth, c_hinge, mk, ml, a, s, mt, m22, g, kgd, cgd,
                   phi_end, kend, cend):
    """Mass matrix, the generalised forces without damping, and the damping matrix.

    Scalars only (no arrays), so that the hot loop carries no reference counting. ``mk`` is
    the spring torque at ``phi``. Damping is returned as a matrix C (generalised force -C q')
    so that the step can treat it implicitly: a large hinge damping on the light leg would
    otherwise limit the step.
    """
    m12 = ml * a * cth
    # ground at the foot: spring-damper that pushes but never pulls (Eq 24, interpreted)
    yp = y + s * sth
    jy = s * cth  # y_P' = y' + jy varphi'
    fk = 0.0
    cg = 0.0
    if yp < 0.0:
        fk = -kgd * yp
        if fk - cgd * (vy + jy * vphi) > 0.0:
            cg = cgd
        else:
            fk = 0.0  # the damper would pull: the foot leaves faster than the ground recovers
    # end stop beyond the full stroke: stiff spring-damper, pushes only
    ks = 0.0
    cs = 0.0
    over = phi - phi_end
    if over > 0.0:
        ks = kend * over
        if ks + cend * vphi > 0.0:
            cs = cend
        else:
            ks = 0.0
    qy = -mt * g + fk + ml * a * sth * vphi * vphi
    qphi = -ml * g * a * cth - mk - ks + jy * fk
    c11 = cg
    c12 = cg * jy
    c22 = c_hinge + cs + cg * jy * jy
    return mt, m12, m22, qy, qphi, c11, c12, c22, fk, cg, ks, cs, yp, over, jy


@nb.njit(inline="always", **_jit)
def _forces_trig(y, vy, phi, vphi, cth, sth, c_hinge, p, tables):
    ml = p[P_ML]
    a = p[P_A]
    return _forces_scalar(
        y, vy, phi, vphi, cth, sth, c_hinge, spring_torque_only(phi, p, tables), ml, a, p[P_S],
        p[P_MC] + ml, ml * a * a + p[P_JQ], p[P_G], p[P_KGD], p[P_CGD], p[P_PHI_END], p[P_KEND],
        p[P_CEND],
    )


@nb.njit(**_jit)
def _forces(y, vy, phi, vphi, c_hinge, p, tables):
    th = p[P_TH0] + phi
    cth = math.cos(th)
    sth = math.sin(th)
    r = _forces_trig(y, vy, phi, vphi, cth, sth, c_hinge, p, tables)
    return r + (sth, cth)


@nb.njit(**_jit)
def _accelerations(y, vy, phi, vphi, c_hinge, p, tables):
    """Instantaneous accelerations and ground normal force of the continuous model (no friction)."""
    th = p[P_TH0] + phi
    cth = math.cos(th)
    sth = math.sin(th)
    mt, m12, m22, qy, qphi, c11, c12, c22, fk, cg, ks, cs, yp, over, jy = _forces_trig(
        y, vy, phi, vphi, cth, sth, c_hinge, p, tables
    )
    qy -= c11 * vy + c12 * vphi
    qphi -= c12 * vy + c22 * vphi
    det = mt * m22 - m12 * m12
    ay = (m22 * qy - m12 * qphi) / det
    aphi = (mt * qphi - m12 * qy) / det
    fn = fk - cg * (vy + jy * vphi)
    return ay, aphi, fn


@nb.njit(**_jit)
def _run_one(st, acc, p, tables, c_hinge, ratchet, n_substeps, dt):
    """Advance one lander by n_substeps, state and accumulators held in registers."""
    if acc[A_NONFINITE] != 0.0:
        return
    y = st[0]
    vy = st[1]
    phi = st[2]
    vphi = st[3]
    t = acc[A_T]
    peak_dec = acc[A_PEAK_DEC]
    peak_stroke = acc[A_PEAK_DEC_STROKE]
    peak_fn = acc[A_PEAK_FN]
    inverted = acc[A_INVERTED] != 0.0
    e_d = acc[A_ED]
    w_hinge = acc[A_W_HINGE]
    w_ground = acc[A_W_GROUND]
    w_fric = acc[A_W_FRICTION]
    w_stop = acc[A_W_STOP]
    w_ratchet = acc[A_W_RATCHET]
    phi_max = acc[A_PHI_MAX]
    y_max_post = acc[A_Y_MAX_POST]
    y_min = acc[A_Y_MIN]
    liftoff = acc[A_LIFTOFF]
    a_meas = acc[A_ACC]
    fn = acc[A_FN]
    t_inv = acc[A_T_INV]
    y_inv = acc[A_Y_INV]
    bottomed = acc[A_BOTTOMED]
    t_bottom = acc[A_T_BOTTOM]
    crashed = acc[A_CRASHED]
    s = p[P_S]
    kgd = p[P_KGD]
    kend = p[P_KEND]
    mu = p[P_MU]
    vtol = p[P_VTOL]
    phi_end = p[P_PHI_END]
    inv_dt = 1.0 / dt
    th0 = p[P_TH0]
    th = th0 + phi
    cth = math.cos(th)
    sth = math.sin(th)
    # every per-lander constant as a scalar: the loop passes no arrays to inlined functions,
    # which would otherwise cost reference-count calls on every substep
    ml = p[P_ML]
    a = p[P_A]
    mt = p[P_MC] + ml
    m22 = ml * a * a + p[P_JQ]
    g = p[P_G]
    cgd = p[P_CGD]
    cend = p[P_CEND]
    code = int(p[P_SPRING])
    m0 = p[P_M0]
    k_spring = p[P_K]
    f_sharp = p[P_F]
    row = int(p[P_TABLE])
    h = p[P_TABLE_DPHI]
    inv_h = 1.0 / h
    n_table = tables.shape[2]
    for _ in range(n_substeps):
        # spring torque M_k(varphi), as spring_torque_only, inlined on scalars
        if code == 2:
            mk = k_spring * phi
        elif code == 1 and phi < 0.0:
            mk = k_spring * phi
        else:
            mk = _TWO_OVER_PI * m0 * math.atan(f_sharp * phi)
            if code != 0:
                mk += k_spring * phi
            elif phi > 0.0:
                x = phi * inv_h
                i = int(x)
                if i >= n_table - 1:
                    mk += tables[row, 0, n_table - 1] - m0
                else:
                    w_t = x - i
                    d0 = tables[row, 0, i]
                    mk += d0 - m0 + (tables[row, 0, i + 1] - d0) * w_t
        mt, m12, m22, qy, qphi, c11, c12, c22, fk, cg, ks, cs, yp, over, jy = _forces_scalar(
            y, vy, phi, vphi, cth, sth, c_hinge, mk, ml, a, s, mt, m22, g, kgd, cgd, phi_end,
            kend, cend,
        )
        # (M + dt C) v1 = M v + dt Q: damping implicit, everything else explicit
        a11 = mt + dt * c11
        a12 = m12 + dt * c12
        a22 = m22 + dt * c22
        inv_det_a = 1.0 / (a11 * a22 - a12 * a12)
        r1 = mt * vy + m12 * vphi + dt * qy
        r2 = m12 * vy + m22 * vphi + dt * qphi
        vy1 = (a22 * r1 - a12 * r2) * inv_det_a
        vphi1 = (a11 * r2 - a12 * r1) * inv_det_a
        fn = fk - cg * (vy1 + jy * vphi1)  # the ground force this step applies

        # Coulomb friction at the foot, implicit: the tangential velocity after the step
        # decides the force, so a sliding foot stops exactly instead of chattering.
        ft = 0.0
        mu_n = mu * fn
        jx = -s * sth  # x_P' = jx varphi'
        if mu_n > 0.0:
            w = jx * jx * a11 * inv_det_a  # inverse effective mass of the foot along x
            v_star = jx * vphi1
            sgn = 1.0 if v_star > 0.0 else -1.0
            if (v_star - dt * w * mu_n * sgn) * sgn >= vtol:
                ft = -mu_n * sgn
            else:
                ft = -mu_n * (v_star / (1.0 + dt * w * mu_n / vtol)) / vtol
            vy1 += dt * (-a12 * inv_det_a) * jx * ft
            vphi1 += dt * (a11 * inv_det_a) * jx * ft
            fn = fk - cg * (vy1 + jy * vphi1)

        vphi_damped = vphi1
        vyp_damped = vy1 + jy * vphi1  # the foot's vertical velocity the ground damper acted on
        # The ratchet: while engaged the leg may compress but never turn back (varphi' >= 0).
        # A constraint impulse on varphi alone (a torque between leg and chassis) removes the
        # backward motion: M dv = (0, lam), lam = -varphi' det(M) / M_11.
        lam = 0.0
        if ratchet and vphi1 < 0.0:
            lam = -vphi1 * (mt * m22 - m12 * m12) / mt
            vy1 = vy1 + m12 * vphi1 / mt
            vphi1 = 0.0

        # Energy ledger: each dissipative force's work over the step with the mean of the
        # velocities before and after the kick, which is exactly the kick's kinetic-energy
        # change M (v1 - v0).(v0 + v1)/2: the ledger adds no drift of its own.
        vphi_mid = 0.5 * (vphi + vphi1)
        vy_mid = 0.5 * (vy + vy1)
        w_hinge += c_hinge * vphi_damped * vphi_mid * dt
        # (the elastic part of a contact force, when it acts, is in the potential energy; what
        # is dissipated is the damper's force, or, while a contact is clamped at zero force,
        # the elastic force it no longer applies)
        if over > 0.0:
            if ks > 0.0:
                w_stop += cs * vphi_damped * vphi_mid * dt
            else:
                w_stop += -kend * over * vphi_mid * dt
        if yp < 0.0:
            if fk > 0.0:
                w_ground += cg * vyp_damped * (vy_mid + jy * vphi_mid) * dt
            else:
                w_ground += -kgd * yp * (vy_mid + jy * vphi_mid) * dt
        if ft != 0.0:
            w_fric += -ft * jx * vphi_mid * dt
        w_ratchet += -lam * vphi_mid

        # metrics of this step
        a_meas = (vy1 - vy) * inv_dt
        if a_meas > peak_dec:
            peak_dec = a_meas
        if fn > peak_fn:
            peak_fn = fn
        if not inverted:
            if a_meas > peak_stroke:
                peak_stroke = a_meas
            if vy1 < 0.0:
                e_d += -fn * vy_mid * dt  # Eq 28: F_y dy_G while the chassis moves down
            else:
                # Inversion: positions are piecewise linear in time, so the lowest point is y
                # itself, reached at t; the half step down before it still counts toward E_d.
                # Both are continuous in the parameters (needed by the Table 4 fit).
                e_d += -fn * 0.5 * vy * dt
                inverted = True
                t_inv = t
                y_inv = y
                y_max_post = y

        # drift
        y = y + dt * vy1
        d = dt * vphi1
        phi = phi + d
        vy = vy1
        vphi = vphi1
        t += dt
        # rotate (cos, sin) of the leg angle by d instead of recomputing them
        if -0.02 < d < 0.02:
            d2 = d * d
            cd = 1.0 - d2 * (0.5 - d2 * (1.0 / 24.0 - d2 * (1.0 / 720.0)))
            sd = d * (1.0 - d2 * (1.0 / 6.0 - d2 * (1.0 / 120.0 - d2 * (1.0 / 5040.0))))
            c_new = cth * cd - sth * sd
            sth = sth * cd + cth * sd
            cth = c_new
        else:
            th = th0 + phi
            cth = math.cos(th)
            sth = math.sin(th)

        if inverted:
            if y > y_max_post:
                y_max_post = y
            if y + s * sth > 0.0:
                liftoff = 1.0
        if phi > phi_max:
            phi_max = phi
        if phi > phi_end and bottomed == 0.0:
            bottomed = 1.0
            t_bottom = t
        if y < y_min:
            y_min = y
        if y <= 0.0:
            crashed = 1.0

    st[0] = y
    st[1] = vy
    st[2] = phi
    st[3] = vphi
    acc[A_T] = t
    acc[A_PEAK_DEC] = peak_dec
    acc[A_PEAK_DEC_STROKE] = peak_stroke
    acc[A_PEAK_SF] = peak_dec + p[P_G]
    acc[A_PEAK_FN] = peak_fn
    acc[A_ED] = e_d
    acc[A_W_HINGE] = w_hinge
    acc[A_W_GROUND] = w_ground
    acc[A_W_FRICTION] = w_fric
    acc[A_W_STOP] = w_stop
    acc[A_W_RATCHET] = w_ratchet
    acc[A_PHI_MAX] = phi_max
    acc[A_Y_MAX_POST] = y_max_post
    acc[A_Y_MIN] = y_min
    acc[A_LIFTOFF] = liftoff
    acc[A_ACC] = a_meas
    acc[A_FN] = fn
    acc[A_INVERTED] = 1.0 if inverted else 0.0
    acc[A_T_INV] = t_inv
    acc[A_Y_INV] = y_inv
    acc[A_BOTTOMED] = bottomed
    acc[A_T_BOTTOM] = t_bottom
    acc[A_CRASHED] = crashed
    if not (math.isfinite(y) and math.isfinite(vy) and math.isfinite(phi) and math.isfinite(vphi)):
        acc[A_NONFINITE] = 1.0


@nb.njit(parallel=True, **_jit)
def _step_parallel(state, acc, params, tables, damping, ratchet, n_substeps, dt):
    for i in nb.prange(state.shape[0]):
        _run_one(state[i], acc[i], params[i], tables, damping[i], ratchet[i], n_substeps, dt)


@nb.njit(**_jit)
def _step_serial(state, acc, params, tables, damping, ratchet, n_substeps, dt):
    for i in range(state.shape[0]):
        _run_one(state[i], acc[i], params[i], tables, damping[i], ratchet[i], n_substeps, dt)


#: Batches at least this large use the multi-threaded loop; the result is identical either way.
PARALLEL_THRESHOLD = 64


def step_batch(
    state: np.ndarray,
    acc: np.ndarray,
    params: np.ndarray,
    tables: np.ndarray,
    damping: np.ndarray,
    ratchet: np.ndarray,
    n_substeps: int,
    dt: float,
) -> None:
    """Advance every lander by ``n_substeps`` steps of ``dt`` seconds, in place.

    ``state`` (N, 4) float64, ``acc`` (N, N_ACC) float64, ``params`` (N, N_PARAMS) float64,
    ``tables`` (D, 2, G) float64, ``damping`` (N,) float64 hinge damping in N m s/rad,
    ``ratchet`` (N,) bool. A lander whose state goes non-finite is frozen and flagged in
    ``acc[:, A_NONFINITE]``; the caller turns that into an error.
    """
    if state.shape[0] >= PARALLEL_THRESHOLD:
        _step_parallel(state, acc, params, tables, damping, ratchet, n_substeps, dt)
    else:
        _step_serial(state, acc, params, tables, damping, ratchet, n_substeps, dt)


@nb.njit(**_jit)
def _energy_one(st, p, tables, c_hinge, dt):
    mc = p[P_MC]
    ml = p[P_ML]
    a = p[P_A]
    s = p[P_S]
    g = p[P_G]
    y, vy, phi, vphi = st[0], st[1], st[2], st[3]
    # The stored velocity is the leapfrog half-step one; energy is evaluated with the velocity
    # synchronised to the positions, v + dt/2 * a(q, v), which makes it second-order accurate.
    r = _accelerations(y, vy, phi, vphi, c_hinge, p, tables)
    vy = vy + 0.5 * dt * r[0]
    vphi = vphi + 0.5 * dt * r[1]
    th = p[P_TH0] + phi
    cth = math.cos(th)
    sth = math.sin(th)
    mt = mc + ml
    j = ml * a * a + p[P_JQ]
    kinetic = 0.5 * (mt * vy * vy + 2.0 * ml * a * cth * vy * vphi + j * vphi * vphi)
    potential = mt * g * y + ml * g * a * sth
    _, vk = spring_torque(phi, p, tables)
    over = phi - p[P_PHI_END]
    vstop = 0.5 * p[P_KEND] * over * over if over > 0.0 else 0.0
    yp = y + s * sth
    vground = 0.5 * p[P_KGD] * yp * yp if yp < 0.0 else 0.0
    return kinetic, potential, vk + vstop + vground


@nb.njit(**_jit)
def energy_batch(state, params, tables, damping, dt, out):
    """Kinetic, gravitational and elastic (spring + end stop + ground) energy per lander [J].

    ``dt`` is the step the state was advanced with (0 for a state whose velocity is exact).
    """
    for i in range(state.shape[0]):
        k, v, e = _energy_one(state[i], params[i], tables, damping[i], dt)
        out[i, 0] = k
        out[i, 1] = v
        out[i, 2] = e


@nb.njit(**_jit)
def start_leapfrog(state, params, tables, damping, dt):
    """Turn exact initial velocities into the half-step velocities the integrator stores."""
    for i in range(state.shape[0]):
        st = state[i]
        r = _accelerations(st[0], st[1], st[2], st[3], damping[i], params[i], tables)
        st[1] -= 0.5 * dt * r[0]
        st[3] -= 0.5 * dt * r[1]


@nb.njit(**_jit)
def accelerations_batch(state, params, tables, damping, out):
    """Instantaneous (y'', varphi'', F_n) of each lander without friction (for references)."""
    for i in range(state.shape[0]):
        st = state[i]
        r = _accelerations(st[0], st[1], st[2], st[3], damping[i], params[i], tables)
        out[i, 0] = r[0]
        out[i, 1] = r[1]
        out[i, 2] = r[2]
