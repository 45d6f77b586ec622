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
smooth conservative part. Coulomb friction is applied implicitly within the step (closed form,
so it never chatters), and the ratchet is an impulsive one-way constraint ``varphi' >= 0``.

The state lives in arrays of shape (N, 4) and every lander carries its own parameter row, so
the same code serves one lander and a batch of any size. :func:`run_block` integrates up to
``BLOCK`` landers at once: it copies them into a structure-of-arrays scratch block and runs each
substep as a branch-free loop over the landers, which the compiler vectorises (SIMD); a single
lander runs the same loop with a block of one.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

__all__ = [
    "ACC",
    "BLOCK",
    "N_ACC",
    "N_PARAMS",
    "PAR",
    "SPRING_CODES",
    "energy_batch",
    "run_block",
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
A_COS_TH = 24  # cos of the leg angle theta at the end of the last call (for its consumers)
A_SIN_TH = 25  # sin of it
N_ACC = 26

ACC = {
    name[2:].lower(): value
    for name, value in dict(globals()).items()
    if name.startswith("A_") and isinstance(value, int)
}

_TWO_OVER_PI = 2.0 / math.pi

_jit = dict(nogil=True, cache=True, error_model="numpy")


# Cephes' atan (S. L. Moshier), within 1 ulp of libm's over the whole real line, written
# branch-free so that it vectorises; every spring law of this module uses it.
_T3P8 = 2.41421356237309504880  # tan(3 pi / 8)
_MOREBITS = 6.123233995736765886130e-17  # pi/2 - float(pi/2)
_AP0, _AP1, _AP2, _AP3, _AP4 = (
    -8.750608600031904122785e-01, -1.615753718733365076637e1, -7.500855792314704667340e1,
    -1.228866684490136173410e2, -6.485021904942025371773e1,
)
_AQ0, _AQ1, _AQ2, _AQ3, _AQ4 = (
    2.485846490142306297962e1, 1.650270098316988542046e2, 4.328810604912902668951e2,
    4.853903996359136964868e2, 1.945506571482613964425e2,
)


@nb.njit(inline="always", **_jit)
def _atan(x):
    """arctan(x), branch-free (Cephes' range reduction and rational approximation)."""
    ax = abs(x)
    big = ax > _T3P8
    mid = ax > 0.66
    # reduced argument: -1/x beyond tan(3 pi/8), (x - 1)/(x + 1) beyond 0.66, else x
    num = -1.0 if big else (ax - 1.0 if mid else ax)
    den = ax if big else (ax + 1.0 if mid else 1.0)
    xr = num / den
    y0 = 0.5 * math.pi if big else (0.25 * math.pi if mid else 0.0)
    more = _MOREBITS if big else (0.5 * _MOREBITS if mid else 0.0)
    z = xr * xr
    pz = (((_AP0 * z + _AP1) * z + _AP2) * z + _AP3) * z + _AP4
    qz = ((((z + _AQ0) * z + _AQ1) * z + _AQ2) * z + _AQ3) * z + _AQ4
    r = y0 + ((xr * (z * pz / qz) + xr) + more)
    return -r if x < 0.0 else r


# Cephes' sin and cos (S. L. Moshier), within 1 ulp of 1 of libm's for |x| < 1e9, written
# branch-free so that a block of landers gets its (cos, sin) in SIMD.
_SIN0, _SIN1, _SIN2, _SIN3, _SIN4, _SIN5 = (
    1.58962301576546568060e-10, -2.50507477628578072866e-8, 2.75573136213857245213e-6,
    -1.98412698295895385996e-4, 8.33333333332211858878e-3, -1.66666666666666307295e-1,
)
_COS0, _COS1, _COS2, _COS3, _COS4, _COS5 = (
    -1.13585365213876817300e-11, 2.08757008419747316778e-9, -2.75573141792967388112e-7,
    2.48015872888517045348e-5, -1.38888888888730564116e-3, 4.16666666666665929218e-2,
)
_DP1, _DP2, _DP3 = 7.85398125648498535156e-1, 3.77489470793079817668e-8, 2.69515142907905952645e-15
#: beyond this |x| the reduction loses digits: callers use libm's cos and sin instead
SINCOS_MAX_ARG = 1e9


@nb.njit(inline="always", **_jit)
def _cos_sin(x):
    """(cos x, sin x) for |x| <= SINCOS_MAX_ARG, branch-free (Cephes' octant reduction)."""
    ax = abs(x)
    octant = np.floor(ax * (4.0 / math.pi))
    j = int(octant)
    odd = j & 1
    j = (j + odd) & 7  # even: 0, 2, 4 or 6
    octant = octant + odd
    z = ((ax - octant * _DP1) - octant * _DP2) - octant * _DP3  # |z| <= pi/4, extended precision
    zz = z * z
    ps = z + z * (zz * (((((_SIN0 * zz + _SIN1) * zz + _SIN2) * zz + _SIN3) * zz + _SIN4) * zz
                        + _SIN5))
    pc = 1.0 - 0.5 * zz + zz * zz * (((((_COS0 * zz + _COS1) * zz + _COS2) * zz + _COS3) * zz
                                      + _COS4) * zz + _COS5)
    swap = j == 2 or j == 6
    sin_x = pc if swap else ps
    cos_x = ps if swap else pc
    sin_x = -sin_x if (j > 3) != (x < 0.0) else sin_x
    cos_x = -cos_x if j == 2 or j == 4 else cos_x
    return cos_x, sin_x


@nb.njit(inline="always", **_jit)
def _cos_sin_scalar(x):
    """(cos x, sin x) for any x: :func:`_cos_sin` where it is accurate, libm's beyond."""
    if abs(x) <= SINCOS_MAX_ARG:
        return _cos_sin(x)
    return math.cos(x), math.sin(x)


@nb.njit(inline="always", **_jit)
def _arctan_torque(phi, m0, f):
    """(2/pi) M_0 arctan(f phi) of Eqs 26-27."""
    return _TWO_OVER_PI * m0 * _atan(f * phi)


@nb.njit(**_jit)
def _arctan_preload(phi, m0, f):
    """(2/pi) M_0 arctan(f phi) of Eqs 26-27 and its integral from 0 (the potential)."""
    fp = f * phi
    at = _atan(fp)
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
def _spring_law(code, phi, linear, preload, drum):
    """M_k(varphi) of spring model ``code`` from its parts: ``linear`` k varphi, ``preload``
    (2/pi) M_0 atan(f varphi) and ``drum`` the synthesised drum's torque above M_0 (read only by
    the drum, for varphi > 0). Selects only, so that the kernel's block loop vectorises."""
    # (A) Eq 25, and Eq 27 below rest; (B)/(C) Eq 26 and (D) Eq 27; (D) the synthesised drum:
    # the preload engages as in Eq 26, then the drum's own torque (one expression: selects)
    only_linear = (code == 2.0) | ((code == 1.0) & (phi < 0.0))
    with_drum = preload + drum if phi > 0.0 else preload
    return linear if only_linear else (preload + linear if code != 0.0 else with_drum)


@nb.njit(inline="always", **_jit)
def spring_torque_only(phi, p, tables):
    """Restoring torque M_k(varphi) of the spring model (positive opposes compression)."""
    code = p[P_SPRING]
    drum = _drum_excess(phi, p, tables)[0] if code == 0.0 and phi > 0.0 else 0.0
    return _spring_law(code, phi, p[P_K] * phi, _arctan_torque(phi, p[P_M0], p[P_F]), drum)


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
def _forces_scalar(y, vy, phi, vphi, cth, sth, c_hinge, mk, mla, mlga, mtg, s, mt, m22, kgd, cgd,
                   phi_end, kend, cend):
    """Mass matrix, the generalised forces without damping, and the damping matrix.

    Scalars only (no arrays) and no branches (selects only), so that the block loop that
    inlines it carries no reference counting and vectorises. ``mk`` is the spring torque at
    ``phi``; ``mla = m_l a``, ``mlga = m_l g a``, ``mtg = M_t g``. Damping is returned as a
    matrix C (generalised force -C q') so that the step can treat it implicitly: a large hinge
    damping on the light leg would otherwise limit the step.
    """
    m12 = mla * cth
    # ground at the foot: spring-damper that pushes but never pulls (Eq 24, interpreted); when
    # the damper would pull, the foot leaves faster than the ground recovers and no force acts
    yp = y + s * sth
    jy = s * cth  # y_P' = y' + jy varphi'
    fk_free = -kgd * yp
    contact = yp < 0.0 and fk_free - cgd * (vy + jy * vphi) > 0.0
    fk = fk_free if contact else 0.0
    cg = cgd if contact else 0.0
    # end stop beyond the full stroke: stiff spring-damper, pushes only
    over = phi - phi_end
    ks_free = kend * over
    stop = over > 0.0 and ks_free + cend * vphi > 0.0
    ks = ks_free if stop else 0.0
    cs = cend if stop else 0.0
    qy = -mtg + fk + mla * sth * vphi * vphi
    qphi = -mlga * cth - mk - ks + jy * fk
    c11 = cg
    c12 = cg * jy
    c22 = c_hinge + cs + cg * jy * jy
    return mt, m12, m22, qy, qphi, c11, c12, c22, fk, cg, ks, cs, yp, over, jy


@nb.njit(inline="always", **_jit)
def _forces_trig(y, vy, phi, vphi, cth, sth, c_hinge, p, tables):
    ml = p[P_ML]
    a = p[P_A]
    mt = p[P_MC] + ml
    return _forces_scalar(
        y, vy, phi, vphi, cth, sth, c_hinge, spring_torque_only(phi, p, tables), ml * a,
        ml * p[P_G] * a, mt * p[P_G], p[P_S], mt, ml * a * a + p[P_JQ], p[P_KGD], p[P_CGD],
        p[P_PHI_END], p[P_KEND], p[P_CEND],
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


# ------------------------------------------------------------------ the SIMD block loop --
#: Landers integrated together by one call of :func:`run_block`. The scratch rows below hold
#: one block in structure-of-arrays form, and the lander loop inside each substep is written
#: without branches, so the compiler turns it into SIMD code (4 landers per instruction with
#: AVX2). With a compile-time block width the rows sit a known distance apart, which is what
#: lets the compiler prove the loop free of dependences between landers.
BLOCK = 32

# running quantities (read and written every substep)
_Y, _VY, _PHI, _VPHI, _CTH, _STH, _T = 0, 1, 2, 3, 4, 5, 6
_PEAK, _PEAK_STROKE, _PEAK_FN, _INV, _ED = 7, 8, 9, 10, 11
_W_HINGE, _W_GROUND, _W_FRIC, _W_STOP, _W_RATCHET = 12, 13, 14, 15, 16
_PHI_MAX, _Y_MAX_POST, _Y_MIN, _LIFTOFF, _ACC, _FN = 17, 18, 19, 20, 21, 22
_T_INV, _Y_INV, _BOTTOMED, _T_BOTTOM, _CRASHED = 23, 24, 25, 26, 27
_DRUM = 28  # the drum's torque above its preload at this substep's varphi (table lookup)
_BIG_TURN = 29  # 1 where (cos, sin) need libm: a turn too large for the rotation series
# per-lander constants (read only)
_S, _KGD, _KEND, _MU, _VTOL, _PHI_END, _TH0 = 30, 31, 32, 33, 34, 35, 36
_MLA, _MLGA, _MTG, _MT, _M22, _CGD, _CEND = 37, 38, 39, 40, 41, 42, 43
_CODE, _PRE, _K, _F, _ROW0, _INV_H, _END_EXCESS, _M0 = 44, 45, 46, 47, 48, 49, 50, 51
_C_HINGE, _RATCHET, _INV_MT = 52, 53, 54
_MK = 55  # the spring torque M_k at this substep's varphi
_VY1, _VPHI1, _FT, _CG, _FK, _KS, _CS = 56, 57, 58, 59, 60, 61, 62  # mid-step values
_N_ROWS = 63


@nb.njit(inline="always", **_jit)
def _lander_now(sc, j):
    """Lander ``j``'s state at the start of the substep from the scratch block: y, y', varphi,
    varphi', cos and sin of theta, t, the leg length and whether it has inverted."""
    return (sc[_Y, j], sc[_VY, j], sc[_PHI, j], sc[_VPHI, j], sc[_CTH, j], sc[_STH, j],
            sc[_T, j], sc[_S, j], sc[_INV, j] != 0.0)


@nb.njit(inline="always", **_jit)
def _store_mid_step(sc, j, vy1, vphi1, fn, ft, cg, fk, ks, cs):
    """What the first half of a substep hands to the second (velocities after the implicit
    solve and friction, the ground's normal and friction forces, the contact terms)."""
    sc[_VY1, j] = vy1
    sc[_VPHI1, j] = vphi1
    sc[_FN, j] = fn
    sc[_FT, j] = ft
    sc[_CG, j] = cg
    sc[_FK, j] = fk
    sc[_KS, j] = ks
    sc[_CS, j] = cs


@nb.njit(inline="always", **_jit)
def _load_mid_step(sc, j):
    return (sc[_VY1, j], sc[_VPHI1, j], sc[_FN, j], sc[_FT, j], sc[_CG, j], sc[_FK, j],
            sc[_KS, j], sc[_CS, j])


@nb.njit(**_jit)
def run_block(lo, hi, state, acc, params, tables, damping, ratchet, active, n_substeps, dt):
    """Advance landers ``lo`` to ``hi - 1`` (at most BLOCK of them) by ``n_substeps`` steps.

    ``damping`` [N m s/rad], ``ratchet`` and ``active`` (bool or 0/1 numbers) are indexed by
    lander like ``state`` (an empty ``active`` means every lander).
    Landers that are not ``active``, or that have gone non-finite, are computed with the others
    but left as they were. Each lander's arithmetic is the same whatever the block holds, and
    the compiled SIMD and scalar forms of the loop perform the same IEEE operations, so one
    lander gives bit for bit the same numbers alone or in any batch.
    """
    m = hi - lo
    if m < 0 or m > BLOCK:
        raise ValueError("run_block: hi - lo must lie in [0, BLOCK]")
    sc = np.empty((_N_ROWS, BLOCK))
    n_table = tables.shape[2]
    flat = tables.ravel()
    for j in range(m):
        i = lo + j
        phi = state[i, 2]
        sc[_Y, j] = state[i, 0]
        sc[_VY, j] = state[i, 1]
        sc[_PHI, j] = phi
        sc[_VPHI, j] = state[i, 3]
        sc[_T, j] = acc[i, A_T]
        sc[_PEAK, j] = acc[i, A_PEAK_DEC]
        sc[_PEAK_STROKE, j] = acc[i, A_PEAK_DEC_STROKE]
        sc[_PEAK_FN, j] = acc[i, A_PEAK_FN]
        sc[_INV, j] = acc[i, A_INVERTED]
        sc[_ED, j] = acc[i, A_ED]
        sc[_W_HINGE, j] = acc[i, A_W_HINGE]
        sc[_W_GROUND, j] = acc[i, A_W_GROUND]
        sc[_W_FRIC, j] = acc[i, A_W_FRICTION]
        sc[_W_STOP, j] = acc[i, A_W_STOP]
        sc[_W_RATCHET, j] = acc[i, A_W_RATCHET]
        sc[_PHI_MAX, j] = acc[i, A_PHI_MAX]
        sc[_Y_MAX_POST, j] = acc[i, A_Y_MAX_POST]
        sc[_Y_MIN, j] = acc[i, A_Y_MIN]
        sc[_LIFTOFF, j] = acc[i, A_LIFTOFF]
        sc[_ACC, j] = acc[i, A_ACC]
        sc[_FN, j] = acc[i, A_FN]
        sc[_T_INV, j] = acc[i, A_T_INV]
        sc[_Y_INV, j] = acc[i, A_Y_INV]
        sc[_BOTTOMED, j] = acc[i, A_BOTTOMED]
        sc[_T_BOTTOM, j] = acc[i, A_T_BOTTOM]
        sc[_CRASHED, j] = acc[i, A_CRASHED]
        ml = params[i, P_ML]
        a = params[i, P_A]
        mt = params[i, P_MC] + ml
        g = params[i, P_G]
        row = int(params[i, P_TABLE])
        sc[_S, j] = params[i, P_S]
        sc[_KGD, j] = params[i, P_KGD]
        sc[_KEND, j] = params[i, P_KEND]
        sc[_MU, j] = params[i, P_MU]
        sc[_VTOL, j] = params[i, P_VTOL]
        sc[_PHI_END, j] = params[i, P_PHI_END]
        sc[_TH0, j] = params[i, P_TH0]
        sc[_MLA, j] = ml * a
        sc[_MLGA, j] = ml * g * a
        sc[_MTG, j] = mt * g
        sc[_MT, j] = mt
        sc[_INV_MT, j] = 1.0 / mt
        sc[_M22, j] = ml * a * a + params[i, P_JQ]
        sc[_CGD, j] = params[i, P_CGD]
        sc[_CEND, j] = params[i, P_CEND]
        sc[_CODE, j] = params[i, P_SPRING]
        sc[_PRE, j] = _TWO_OVER_PI * params[i, P_M0]
        sc[_K, j] = params[i, P_K]
        sc[_F, j] = params[i, P_F]
        sc[_ROW0, j] = row * 2 * n_table
        sc[_INV_H, j] = 1.0 / params[i, P_TABLE_DPHI]
        sc[_END_EXCESS, j] = tables[row, 0, n_table - 1] - params[i, P_M0]
        sc[_M0, j] = params[i, P_M0]
        sc[_C_HINGE, j] = damping[i]
        sc[_RATCHET, j] = 1.0 if ratchet[i] != 0 else 0.0
    # (cos, sin) of each leg angle theta_0 + varphi, in SIMD; libm's where the angle is huge
    for j in range(m):
        th = sc[_TH0, j] + sc[_PHI, j]
        cth, sth = _cos_sin(th)
        sc[_CTH, j] = cth
        sc[_STH, j] = sth
        sc[_BIG_TURN, j] = 0.0 if abs(th) <= SINCOS_MAX_ARG else 1.0  # (NaN included)
    inv_dt = 1.0 / dt
    x_last = float(n_table - 1)
    for _ in range(n_substeps):
        # (cos, sin) from libm where the last step's flag asks for it; then the drum table lookup
        # (a gather, kept out of the SIMD loops): the excess of the synthesised drum's torque
        # over M_0 at varphi, constant beyond the stroke
        for j in range(m):
            if sc[_BIG_TURN, j] != 0.0:
                cth, sth = _cos_sin_scalar(sc[_TH0, j] + sc[_PHI, j])
                sc[_CTH, j] = cth
                sc[_STH, j] = sth
            x = sc[_PHI, j] * sc[_INV_H, j]
            xc = x if x < x_last else x_last  # (NaN goes to x_last: the index stays valid)
            xc = xc if xc > 0.0 else 0.0
            k = int(xc)
            k = k if k < n_table - 2 else n_table - 2
            o = int(sc[_ROW0, j]) + k
            d0 = flat[o]
            sc[_DRUM, j] = (sc[_END_EXCESS, j] if x >= x_last
                            else d0 - sc[_M0, j] + (flat[o + 1] - d0) * (x - k))
        for j in range(m):
            phi = sc[_PHI, j]
            # spring torque M_k(varphi), as spring_torque_only
            sc[_MK, j] = _spring_law(sc[_CODE, j], phi, sc[_K, j] * phi,
                                     sc[_PRE, j] * _atan(sc[_F, j] * phi), sc[_DRUM, j])
        for j in range(m):
            y, vy, phi, vphi, cth, sth, t, s, inverted = _lander_now(sc, j)
            phi_end = sc[_PHI_END, j]
            yp = y + s * sth  # foot height
            # metrics of the state the previous substep reached (each update is idempotent, so
            # doing it here, and once more after the last substep, counts every state once)
            sc[_Y_MAX_POST, j] = y if inverted and y > sc[_Y_MAX_POST, j] else sc[_Y_MAX_POST, j]
            sc[_LIFTOFF, j] = 1.0 if inverted and yp > 0.0 else sc[_LIFTOFF, j]
            sc[_PHI_MAX, j] = phi if phi > sc[_PHI_MAX, j] else sc[_PHI_MAX, j]
            first_bottom = phi > phi_end and sc[_BOTTOMED, j] == 0.0
            sc[_T_BOTTOM, j] = t if first_bottom else sc[_T_BOTTOM, j]
            sc[_BOTTOMED, j] = 1.0 if first_bottom else sc[_BOTTOMED, j]
            sc[_Y_MIN, j] = y if y < sc[_Y_MIN, j] else sc[_Y_MIN, j]
            sc[_CRASHED, j] = 1.0 if y <= 0.0 else sc[_CRASHED, j]

            c_hinge = sc[_C_HINGE, j]
            kgd = sc[_KGD, j]
            kend = sc[_KEND, j]
            mk = sc[_MK, j]

            mt, m12, m22, qy, qphi, _, c12, c22, fk, cg, ks, cs, _, over, jy = _forces_scalar(
                y, vy, phi, vphi, cth, sth, c_hinge, mk, sc[_MLA, j], sc[_MLGA, j], sc[_MTG, j],
                s, sc[_MT, j], sc[_M22, j], kgd, sc[_CGD, j], phi_end, kend, sc[_CEND, j],
            )
            # (M + dt C) v1 = M v + dt Q: damping implicit, everything else explicit
            a11 = mt + dt * cg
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
            mu_n = sc[_MU, j] * fn
            vtol = sc[_VTOL, j]
            jx = -s * sth  # x_P' = jx varphi'
            w = jx * jx * a11 * inv_det_a  # inverse effective mass of the foot along x
            v_star = jx * vphi1
            sgn = 1.0 if v_star > 0.0 else -1.0
            sliding = (v_star - dt * w * mu_n * sgn) * sgn >= vtol
            ft = -mu_n * sgn if sliding else -mu_n * v_star / (vtol + dt * w * mu_n)
            friction = mu_n > 0.0
            ft = ft if friction else 0.0
            vy1 = vy1 + dt * (-a12 * inv_det_a) * jx * ft if friction else vy1
            vphi1 = vphi1 + dt * (a11 * inv_det_a) * jx * ft if friction else vphi1
            fn = fk - cg * (vy1 + jy * vphi1) if friction else fn

            _store_mid_step(sc, j, vy1, vphi1, fn, ft, cg, fk, ks, cs)
        # the second half of the step, split off because a lander's substep is one long chain
        # of dependent operations: shorter loops let the processor overlap more landers' chains
        for j in range(m):
            y, vy, phi, vphi, cth, sth, t, s, inverted = _lander_now(sc, j)
            vy1, vphi1, fn, ft, cg, fk, ks, cs = _load_mid_step(sc, j)
            c_hinge = sc[_C_HINGE, j]
            kgd = sc[_KGD, j]
            kend = sc[_KEND, j]
            mt = sc[_MT, j]
            m22 = sc[_M22, j]
            m12 = sc[_MLA, j] * cth
            jy = s * cth
            jx = -s * sth
            yp = y + s * sth
            over = phi - sc[_PHI_END, j]
            vphi_damped = vphi1
            vyp_damped = vy1 + jy * vphi1  # the foot's vertical velocity the ground damper saw
            # The ratchet: while engaged the leg may compress but never turn back (varphi' >= 0).
            # A constraint impulse on varphi alone (a torque between leg and chassis) removes the
            # backward motion: M dv = (0, lam), lam = -varphi' det(M) / M_11.
            held = sc[_RATCHET, j] != 0.0 and vphi1 < 0.0
            inv_mt = sc[_INV_MT, j]
            lam = -vphi1 * (mt * m22 - m12 * m12) * inv_mt if held else 0.0
            vy1 = vy1 + m12 * vphi1 * inv_mt if held else vy1
            vphi1 = 0.0 if held else vphi1

            # Energy ledger: each dissipative force's work over the step with the mean of the
            # velocities before and after the kick, which is exactly the kick's kinetic-energy
            # change M (v1 - v0).(v0 + v1)/2: the ledger adds no drift of its own. (The elastic
            # part of a contact force, when it acts, is in the potential energy; what is
            # dissipated is the damper's force, or, while a contact is clamped at zero force,
            # the elastic force it no longer applies.)
            vphi_mid = 0.5 * (vphi + vphi1)
            vy_mid = 0.5 * (vy + vy1)
            sc[_W_HINGE, j] += c_hinge * vphi_damped * vphi_mid * dt
            w_stop = (cs * vphi_damped * vphi_mid * dt if ks > 0.0
                      else -kend * over * vphi_mid * dt)
            sc[_W_STOP, j] += w_stop if over > 0.0 else 0.0
            vyp_mid = vy_mid + jy * vphi_mid
            w_ground = cg * vyp_damped * vyp_mid * dt if fk > 0.0 else -kgd * yp * vyp_mid * dt
            sc[_W_GROUND, j] += w_ground if yp < 0.0 else 0.0
            sc[_W_FRIC, j] += -ft * jx * vphi_mid * dt if ft != 0.0 else 0.0
            sc[_W_RATCHET, j] += -lam * vphi_mid

            # metrics of this step
            a_meas = (vy1 - vy) * inv_dt
            sc[_ACC, j] = a_meas
            sc[_PEAK, j] = a_meas if a_meas > sc[_PEAK, j] else sc[_PEAK, j]
            sc[_PEAK_FN, j] = fn if fn > sc[_PEAK_FN, j] else sc[_PEAK_FN, j]
            sc[_PEAK_STROKE, j] = (a_meas if not inverted and a_meas > sc[_PEAK_STROKE, j]
                                   else sc[_PEAK_STROKE, j])
            moving_down = vy1 < 0.0
            # E_d of Eq 28 is F_y dy_G while the chassis moves down. At the inversion positions
            # are piecewise linear in time, so the lowest point is y itself, reached at t, and
            # the half step down before it still counts toward E_d: both are continuous in the
            # parameters (the Table 4 fit needs that).
            e_d = -fn * vy_mid * dt if moving_down else -fn * 0.5 * vy * dt
            sc[_ED, j] += 0.0 if inverted else e_d
            inverts = not inverted and not moving_down
            sc[_T_INV, j] = t if inverts else sc[_T_INV, j]
            sc[_Y_INV, j] = y if inverts else sc[_Y_INV, j]
            sc[_Y_MAX_POST, j] = y if inverts else sc[_Y_MAX_POST, j]
            sc[_INV, j] = 1.0 if inverted or inverts else 0.0

            # drift, and (cos, sin) of the leg angle rotated by d instead of recomputed
            d = dt * vphi1
            sc[_Y, j] = y + dt * vy1
            sc[_PHI, j] = phi + d
            sc[_VY, j] = vy1
            sc[_VPHI, j] = vphi1
            sc[_T, j] = t + dt
            d2 = d * d
            cd = 1.0 - d2 * (0.5 - d2 * (1.0 / 24.0 - d2 * (1.0 / 720.0)))
            sd = d * (1.0 - d2 * (1.0 / 6.0 - d2 * (1.0 / 120.0 - d2 * (1.0 / 5040.0))))
            sc[_CTH, j] = cth * cd - sth * sd
            sc[_STH, j] = sth * cd + cth * sd
            sc[_BIG_TURN, j] = 0.0 if -0.02 < d < 0.02 else 1.0  # the series' error > 1e-16
    for j in range(m):
        if sc[_BIG_TURN, j] != 0.0:
            cth, sth = _cos_sin_scalar(sc[_TH0, j] + sc[_PHI, j])
            sc[_CTH, j] = cth
            sc[_STH, j] = sth
    for j in range(m):
        i = lo + j
        if (active.size and active[i] == 0) or acc[i, A_NONFINITE] != 0.0:
            continue
        y = sc[_Y, j]
        vy = sc[_VY, j]
        phi = sc[_PHI, j]
        vphi = sc[_VPHI, j]
        t = sc[_T, j]
        inverted = sc[_INV, j] != 0.0
        # the metrics of the state the last substep reached
        if inverted and y > sc[_Y_MAX_POST, j]:
            sc[_Y_MAX_POST, j] = y
        if inverted and y + sc[_S, j] * sc[_STH, j] > 0.0:
            sc[_LIFTOFF, j] = 1.0
        if phi > sc[_PHI_MAX, j]:
            sc[_PHI_MAX, j] = phi
        if phi > sc[_PHI_END, j] and sc[_BOTTOMED, j] == 0.0:
            sc[_BOTTOMED, j] = 1.0
            sc[_T_BOTTOM, j] = t
        if y < sc[_Y_MIN, j]:
            sc[_Y_MIN, j] = y
        if y <= 0.0:
            sc[_CRASHED, j] = 1.0
        state[i, 0] = y
        state[i, 1] = vy
        state[i, 2] = phi
        state[i, 3] = vphi
        acc[i, A_T] = t
        acc[i, A_PEAK_DEC] = sc[_PEAK, j]
        acc[i, A_PEAK_DEC_STROKE] = sc[_PEAK_STROKE, j]
        acc[i, A_PEAK_SF] = sc[_PEAK, j] + params[i, P_G]
        acc[i, A_PEAK_FN] = sc[_PEAK_FN, j]
        acc[i, A_INVERTED] = sc[_INV, j]
        acc[i, A_ED] = sc[_ED, j]
        acc[i, A_W_HINGE] = sc[_W_HINGE, j]
        acc[i, A_W_GROUND] = sc[_W_GROUND, j]
        acc[i, A_W_FRICTION] = sc[_W_FRIC, j]
        acc[i, A_W_STOP] = sc[_W_STOP, j]
        acc[i, A_W_RATCHET] = sc[_W_RATCHET, j]
        acc[i, A_PHI_MAX] = sc[_PHI_MAX, j]
        acc[i, A_Y_MAX_POST] = sc[_Y_MAX_POST, j]
        acc[i, A_Y_MIN] = sc[_Y_MIN, j]
        acc[i, A_LIFTOFF] = sc[_LIFTOFF, j]
        acc[i, A_ACC] = sc[_ACC, j]
        acc[i, A_FN] = sc[_FN, j]
        acc[i, A_T_INV] = sc[_T_INV, j]
        acc[i, A_Y_INV] = sc[_Y_INV, j]
        acc[i, A_BOTTOMED] = sc[_BOTTOMED, j]
        acc[i, A_T_BOTTOM] = sc[_T_BOTTOM, j]
        acc[i, A_CRASHED] = sc[_CRASHED, j]
        acc[i, A_COS_TH] = sc[_CTH, j]
        acc[i, A_SIN_TH] = sc[_STH, j]
        if not (math.isfinite(y) and math.isfinite(vy) and math.isfinite(phi)
                and math.isfinite(vphi)):
            acc[i, A_NONFINITE] = 1.0  # frozen from now on; the caller raises


@nb.njit(**_jit)
def _step_serial(state, acc, params, tables, damping, ratchet, active, n_substeps, dt):
    n = state.shape[0]
    for lo in range(0, n, BLOCK):
        run_block(lo, min(lo + BLOCK, n), state, acc, params, tables, damping, ratchet, active,
                  n_substeps, dt)


@nb.njit(parallel=True, **_jit)
def _step_parallel(state, acc, params, tables, damping, ratchet, active, n_substeps, dt):
    n = state.shape[0]
    for b in nb.prange((n + BLOCK - 1) // BLOCK):
        lo = b * BLOCK
        run_block(lo, min(lo + BLOCK, n), state, acc, params, tables, damping, ratchet, active,
                  n_substeps, dt)


#: Batches of more than this many blocks use the multi-threaded loop (identical results).
PARALLEL_THRESHOLD = 2 * BLOCK


_EVERY = np.zeros(0, dtype=np.bool_)  # the ``active`` that means every lander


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
    fn = _step_parallel if state.shape[0] > PARALLEL_THRESHOLD else _step_serial
    fn(state, acc, params, tables, damping, ratchet, _EVERY, n_substeps, dt)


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
