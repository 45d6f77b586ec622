"""The compiled fixed-step integrator of the planar (3 d.o.f.) lander (derivation:
docs/planar_model.md).

Generalised coordinates ``q = (x, y, psi, varphi_1, varphi_23)``: the centre O of the hinge
circle in the plane of symmetry (x horizontal towards leg 1, y up) [m], the pitch psi [rad], the
deflection of leg 1 and that of legs 2 and 3, which move as mirror images [rad]. Every force on
legs 2 and 3 is taken in 3D (their feet slide radially and out of the plane) and enters the
generalised forces twice, so the model is the exact restriction of the three-legged lander to its
symmetric motions. With ``M(q)`` the mass matrix (docs §4), ``h(q, q')`` the velocity-product
terms, ``C(q)`` the damping matrix and ``Q`` the other generalised forces::

    M q'' = Q(q, q') - h(q, q') - C(q) q' + J_t^T D F_t

The time scheme is the first core's (docs/model.md §6): semi-implicit (symplectic) Euler started
with a half kick (leapfrog), damping implicit, ``(M + dt C) v* = M v + dt (Q - h)``; Coulomb
friction implicit through a linear solve whose coefficients come from a sliding predictor (exact
for one foot, docs §6); the ratchets as one-sided velocity constraints (a 2x2 LCP, solved by
enumeration); an exact energy ledger. ``run_block`` integrates up to ``BLOCK`` landers together in
structure-of-arrays scratch, every substep a short chain of branch-free loops over the landers
(a block none of whose feet is in the ground with friction takes the kick without the
friction's solve, and a lander with neither ratchet engaged skips their LCP: a test the
compiler turns into selects in the SIMD loop, a saving for lone landers). Each shortcut skips
work whose result is exactly zero.

The spring laws, the drum-table lookup, the end stops and the branch-free ``atan`` and
``(cos, sin)`` are those of :mod:`vrd_gym.physics.laws` (written once for both cores); the leg's
parameter row is the first core's (:class:`~vrd_gym.physics.kernel.Par`).
"""

from __future__ import annotations

import math
from enum import IntEnum
from typing import Any

import numba as nb
import numpy as np

from . import kernel as K
from . import laws, layout
from .jit import INLINE, cached_njit
from .kernel import Par, spring_torque

__all__ = [
    "ACC",
    "BLOCK",
    "N_ACC",
    "N_CONTROLS",
    "N_OBS",
    "OBS",
    "N_PARAMS",
    "N_STATE",
    "PAR",
    "PARALLEL_THRESHOLD",
    "STATE",
    "accelerations_batch",
    "energy_batch",
    "geometry_batch",
    "run_block",
    "start_leapfrog",
    "step_batch",
]

#: Compiled functions of this core, cached and recompiled when the laws they inline, the layouts
#: or the first core (its spring law and parameter row) change.
_cached = cached_njit(laws, layout, K)


def _layout(name: str, names: str, start: int = 0) -> Any:
    """An IntEnum numbering ``names`` (one string, whitespace-separated) from ``start``, for a
    layout whose names are generated (typed Any: a type checker sees no generated member)."""
    return IntEnum(name, names.split(), start=start)


#: State row of one lander: q, q', and the depth of the dent each foot left in a plastic soil.
STATE = IntEnum("STATE", """
    X Y PITCH PHI1 PHI23
    VX VY VPITCH VPHI1 VPHI23
    DENT1 DENT23
""", start=0)
N_STATE = len(STATE)
#: Index of the rates in the state row (q' = state[V0 : V0 + 5]).
V0 = int(STATE.VX)

#: Parameter row: the first core's row of the leg (its layout, ``kernel.Par``) then these.
PAR = IntEnum("PAR", """
    CHASSIS_MASS COM_HEIGHT PITCH_INERTIA HINGE_RADIUS AXIAL_INERTIA
    SLOPE_SIN SLOPE_COS UNLOADING_STIFFNESS
    CORNER_RADIUS CORNER_BOTTOM CORNER_TOP
    SETTLE_SPEED SETTLE_RATE
""", start=len(Par))
N_PARAMS = len(Par) + len(PAR)

#: Controls of one lander per step (hinge damping [N m s/rad], ratchet engaged 0/1).
CONTROL = IntEnum("CONTROL", "DAMPING1 DAMPING23 RATCHET1 RATCHET23", start=0)
N_CONTROLS = len(CONTROL)

#: Accumulator row: running metrics and the energy ledger (docs §7).
ACC = IntEnum("ACC", """
    T
    PEAK_DEC PEAK_DEC_STROKE PEAK_ACC_MAG PEAK_FN
    INVERTED T_INV N_INV N_MAX_POST N_MIN ED
    W_HINGE W_GROUND W_FRICTION W_STOP W_RATCHET W_BODY
    PHI1_MAX PHI23_MAX BOTTOMED1 BOTTOMED23 T_BOTTOM1 T_BOTTOM23
    CRASHED T_CRASH LIFTOFF
    PITCH_MAX PITCH_RATE_MAX MARGIN_MIN MARGIN_LAST TIPPED T_TIP T_UNSETTLED
    ACC FN FN1 FN23 PULLED1 PULLED23 NONFINITE
""", start=0)
N_ACC = len(ACC)

#: Columns of :func:`geometry_batch`'s observables: the chassis CoM's height above the ground
#: plane [m], its normal velocity [m/s] and speed [m/s], the feet's distances from the ground
#: [m], the stability margin [m], the chassis corners' lowest distance [m], the total CoM along
#: the slope [m].
OBS = _layout("OBS", "NC VN_C SPEED D1 D2 MARGIN DMIN T_G")
N_OBS = len(OBS)

#: Penetrations below this are rounding, not contact [m]: a touchdown state puts its first foot
#: on the ground to the last bit of one arithmetic, which another may place 1e-17 m inside it,
#: switching the ground damper on one step early (4e-9 N of spring force at this depth).
CONTACT_ROUNDING_M = 1e-12

#: Newton iterations of the implicit friction law per substep (docs §6; the kick calls
#: :func:`_newton_step` this many times).
FRICTION_NEWTON_STEPS = 3

#: Legs 2 and 3 in the body frame: radial direction (-1/2, +-sqrt(3)/2) (in-plane, out-of-plane).
_C2 = -0.5
_SQ = 0.8660254037844386  # sqrt(3)/2
_BETA_FACTOR = 0.75  # 1 - c^2 for legs 2-3: the out-of-plane share of their radial direction


# ----------------------------------------------------------------------- the dynamics --
@nb.njit(**INLINE)
def _feet(x, y, cp, sp, c1, s1, c2, s2, rh, s, sa, ca):
    """The feet of leg 1 and leg 2 (body frame: along the in-plane radial axis and up; world:
    x and y) and their distances from the ground plane (docs §3)."""
    xf1 = rh + s * c1
    ef1 = s * s1
    xf2 = _C2 * (rh + s * c2)
    ef2 = s * s2
    fx1 = x + xf1 * cp - ef1 * sp
    fy1 = y + xf1 * sp + ef1 * cp
    fx2 = x + xf2 * cp - ef2 * sp
    fy2 = y + xf2 * sp + ef2 * cp
    return xf1, ef1, xf2, ef2, fx1, fy1, fx2, fy2, sa * fx1 + ca * fy1, sa * fx2 + ca * fy2


@nb.njit(**INLINE)
def _geometry(x, y, cp, sp, c1, s1, c2, s2, ml, mc, a, jq, iax, ic, h, rh, s, mt, sa, ca):
    """Mass matrix and the foot kinematics of the planar lander (docs §3-4).

    Returns the mass matrix entries that vary (``M_xx = M_yy = mt``, ``M_xy = 0``,
    ``M_11 = J``, ``M_22 = 2 J``, ``M_12 = 0``), the feet's distances from the ground plane
    and their normal, tangential and out-of-plane Jacobian entries.
    """
    # leg CoMs in the body frame (xi along the in-plane radial axis, eta up): leg 1 and leg 2
    ra1 = rh + a * c1
    ra2 = rh + a * c2
    xi1 = ra1
    eta1 = a * s1
    xi2 = _C2 * ra2
    eta2 = a * s2
    # dQ/dpsi = R J p, dQ/dtheta = R p_theta (p_theta = (-c a sin th, a cos th))
    gx1 = -eta1 * cp - xi1 * sp
    gy1 = -eta1 * sp + xi1 * cp
    gx2 = -eta2 * cp - xi2 * sp
    gy2 = -eta2 * sp + xi2 * cp
    px1, py1 = -a * s1, a * c1
    px2, py2 = -_C2 * a * s2, a * c2
    tx1 = px1 * cp - py1 * sp
    ty1 = px1 * sp + py1 * cp
    tx2 = px2 * cp - py2 * sp
    ty2 = px2 * sp + py2 * cp
    mxp = -mc * h * cp + ml * (gx1 + 2.0 * gx2)
    myp = -mc * h * sp + ml * (gy1 + 2.0 * gy2)
    beta2 = (iax - jq) * _BETA_FACTOR
    mpp = (ic + mc * h * h + ml * (xi1 * xi1 + eta1 * eta1) + jq
           + 2.0 * (ml * (xi2 * xi2 + eta2 * eta2) + jq + beta2 * c2 * c2))
    mx1 = ml * tx1
    my1 = ml * ty1
    mx2 = 2.0 * ml * tx2
    my2 = 2.0 * ml * ty2
    mp1 = ml * a * (a + rh * c1) + jq
    mp2 = -(ml * a * (a + rh * c2) + jq)  # 2 legs x c = -1/2
    # feet
    xf1, ef1, xf2, ef2, fx1, fy1, fx2, fy2, d1, d2 = _feet(x, y, cp, sp, c1, s1, c2, s2, rh, s,
                                                           sa, ca)
    dpx1 = -ef1 * cp - xf1 * sp
    dpy1 = -ef1 * sp + xf1 * cp
    dpx2 = -ef2 * cp - xf2 * sp
    dpy2 = -ef2 * sp + xf2 * cp
    qx1, qy1 = -s * s1, s * c1
    qx2, qy2 = -_C2 * s * s2, s * c2
    dtx1 = qx1 * cp - qy1 * sp
    dty1 = qx1 * sp + qy1 * cp
    dtx2 = qx2 * cp - qy2 * sp
    dty2 = qx2 * sp + qy2 * cp
    jnp1 = sa * dpx1 + ca * dpy1
    jnt1 = sa * dtx1 + ca * dty1
    jnp2 = sa * dpx2 + ca * dpy2
    jnt2 = sa * dtx2 + ca * dty2
    jtp1 = ca * dpx1 - sa * dpy1
    jtt1 = ca * dtx1 - sa * dty1
    jtp2 = ca * dpx2 - sa * dpy2
    jtt2 = ca * dtx2 - sa * dty2
    jz2 = -_SQ * s * s2  # foot 2 out of the plane: z = sqrt(3)/2 (r_h + s cos th)
    return (mxp, myp, mpp, mx1, my1, mp1, mx2, my2, mp2,
            d1, d2, jnp1, jnt1, jnp2, jnt2, jtp1, jtt1, jtp2, jtt2, jz2,
            xi1, eta1, xi2, eta2, px1, py1, px2, py2, beta2, fx1, fy1, fx2, fy2)


@nb.njit(**INLINE)
def _bias(cp, sp, c1, s1, c2, s2, vpsi, v1, v2, xi1, eta1, xi2, eta2, px1, py1, px2, py2, beta2,
          ml, mc, a, h, rh):
    """The velocity-product terms h(q, q') of Lagrange's equations (docs §4)."""
    w2 = vpsi * vpsi
    # leg accelerations at q'' = 0 in the body frame: -psi'^2 p + 2 psi' th' J p_th + th'^2 p_thth
    jx1, jy1 = -a * c1, -a * s1  # J p_theta
    jx2, jy2 = -a * c2, -_C2 * a * s2
    ux1, uy1 = -a * c1, -a * s1  # p_theta theta (leg 1: c = 1)
    ux2, uy2 = -_C2 * a * c2, -a * s2
    bx1 = -w2 * xi1 + 2.0 * vpsi * v1 * jx1 + v1 * v1 * ux1
    by1 = -w2 * eta1 + 2.0 * vpsi * v1 * jy1 + v1 * v1 * uy1
    bx2 = -w2 * xi2 + 2.0 * vpsi * v2 * jx2 + v2 * v2 * ux2
    by2 = -w2 * eta2 + 2.0 * vpsi * v2 * jy2 + v2 * v2 * uy2
    ax = (bx1 + 2.0 * bx2) * cp - (by1 + 2.0 * by2) * sp
    ay = (bx1 + 2.0 * bx2) * sp + (by1 + 2.0 * by2) * cp
    hx = mc * h * w2 * sp + ml * ax
    hy = -mc * h * w2 * cp + ml * ay
    pp1 = xi1 * px1 + eta1 * py1  # p . p_theta
    pp2 = xi2 * px2 + eta2 * py2
    hp = (ml * (2.0 * vpsi * v1 * pp1 - a * rh * s1 * v1 * v1)
          + 2.0 * (ml * (2.0 * vpsi * v2 * pp2 - _C2 * a * rh * s2 * v2 * v2)
                   - 2.0 * beta2 * c2 * s2 * v2 * vpsi))
    h1 = -ml * w2 * pp1
    h2 = 2.0 * (-ml * w2 * pp2 + beta2 * c2 * s2 * w2)
    return hx, hy, hp, h1, h2


@nb.njit(**INLINE)
def _soil(d, vn, dent, kgd, kun, cgd):
    """Normal force law at a foot (docs §5): the paper's spring-damper (kun = kgd) or the
    partially latching (plastic) spring, pushing only. Returns the elastic force the soil would
    give, the one it gives (0 when the damper would pull), the damping that acts, and the dent."""
    pen = -d
    dent_e = dent if dent > pen else pen
    f_free = kgd * pen + (kun - kgd) * (pen - dent_e)
    contact = pen > CONTACT_ROUNDING_M and f_free > 0.0 and f_free - cgd * vn > 0.0
    return f_free, (f_free if contact else 0.0), (cgd if contact else 0.0), dent_e


@nb.njit(**INLINE)
def _corner(x, y, cp, sp, u, w, sa, ca, vx, vy, vpsi, kgd, cgd):
    """A chassis corner (body point (u, w)) against the ground: the paper's spring-damper."""
    d = sa * (x + u * cp - w * sp) + ca * (y + u * sp + w * cp)
    jp = sa * (-w * cp - u * sp) + ca * (-w * sp + u * cp)
    vn = sa * vx + ca * vy + jp * vpsi
    f_free = -kgd * d
    contact = d < -CONTACT_ROUNDING_M and f_free - cgd * vn > 0.0
    return d, jp, f_free, (f_free if contact else 0.0), (cgd if contact else 0.0)


@nb.njit(**INLINE)
def _lower_corner(cp, sp, sa, ca, rc):
    """The body abscissa (+-R_c) of the lower corner of a pair: against the ground's normal n,
    n . e_r > 0 puts the -R_c corner lower."""
    return -rc if sa * cp + ca * sp > 0.0 else rc


@nb.njit(**INLINE)
def _stop(phi, vphi, phi_end, kend, cend):
    """The end stop beyond the full stroke (:func:`laws.end_stop`): (over, elastic torque,
    damping)."""
    over = phi - phi_end
    ks, cs = laws.end_stop(over, vphi, kend, cend)
    return over, ks, cs


@nb.njit(**INLINE)
def _ldl5(a00, a10, a11, a20, a21, a22, a30, a31, a32, a33, a40, a41, a42, a43, a44):
    """LDL^T of a symmetric positive definite 5x5 matrix (lower triangle given by rows):
    the strictly lower L and the inverse pivots."""
    i0 = 1.0 / a00
    l10 = a10 * i0
    l20 = a20 * i0
    l30 = a30 * i0
    l40 = a40 * i0
    d1 = a11 - l10 * a10
    i1 = 1.0 / d1
    u21 = a21 - l20 * a10
    u31 = a31 - l30 * a10
    u41 = a41 - l40 * a10
    l21 = u21 * i1
    l31 = u31 * i1
    l41 = u41 * i1
    d2 = a22 - l20 * a20 - l21 * u21
    i2 = 1.0 / d2
    u32 = a32 - l30 * a20 - l31 * u21
    u42 = a42 - l40 * a20 - l41 * u21
    l32 = u32 * i2
    l42 = u42 * i2
    d3 = a33 - l30 * a30 - l31 * u31 - l32 * u32
    i3 = 1.0 / d3
    u43 = a43 - l40 * a30 - l41 * u31 - l42 * u32
    l43 = u43 * i3
    d4 = a44 - l40 * a40 - l41 * u41 - l42 * u42 - l43 * u43
    i4 = 1.0 / d4
    return l10, l20, l21, l30, l31, l32, l40, l41, l42, l43, i0, i1, i2, i3, i4


@nb.njit(**INLINE)
def _solve5(f, b0, b1, b2, b3, b4):
    """Solve L D L^T x = b with the factors ``f`` of :func:`_ldl5`."""
    l10, l20, l21, l30, l31, l32, l40, l41, l42, l43, i0, i1, i2, i3, i4 = f
    z1 = b1 - l10 * b0
    z2 = b2 - l20 * b0 - l21 * z1
    z3 = b3 - l30 * b0 - l31 * z1 - l32 * z2
    z4 = b4 - l40 * b0 - l41 * z1 - l42 * z2 - l43 * z3
    x4 = z4 * i4
    x3 = z3 * i3 - l43 * x4
    x2 = z2 * i2 - l32 * x3 - l42 * x4
    x1 = z1 * i1 - l21 * x2 - l31 * x3 - l41 * x4
    x0 = b0 * i0 - l10 * x1 - l20 * x2 - l30 * x3 - l40 * x4
    return x0, x1, x2, x3, x4


@nb.njit(**INLINE)
def _dynamics(x, y, vx, vy, vpsi, v1, v2, cp, sp, c1, s1, c2, s2, phi1, phi2, dent1, dent2,
              mk1, mk2, ch1, ch2, cst):
    """Everything of one state the step needs, from scalars only (inlined in the SIMD loop).

    ``cst``: (m_c, m_l, a, I_Q, I_ax, I_c, h, r_h, s, m_tot, g, k_gd, c_gd, k_unload, sin a,
    cos a, Delta beta, k_end, c_end, R_c, z_bottom, z_top, 1/m_tot, tan a). ``mk1``, ``mk2``: the
    spring torques of leg 1 and of each of legs 2-3; ``ch1``, ``ch2``: their hinge damping.
    Returns the mass matrix (lower triangle), the generalised forces without damping, the
    damping matrix (lower triangle), the contact quantities, the generalised forces without the
    contacts, and what the metrics need (the feet along the slope, the legs' CoMs).
    """
    (mc, ml, a, jq, iax, ic, h, rh, s, mt, g, kgd, cgd, kun, sa, ca, phi_end, kend, cend,
     rc, zb, zt, imt, ta) = cst
    (mxp, myp, mpp, mx1, my1, mp1, mx2, my2, mp2, d1, d2, jnp1, jnt1, jnp2, jnt2, jtp1, jtt1,
     jtp2, jtt2, jz2, xi1, eta1, xi2, eta2, px1, py1, px2, py2, beta2, fx1, fy1, fx2,
     fy2) = _geometry(
        x, y, cp, sp, c1, s1, c2, s2, ml, mc, a, jq, iax, ic, h, rh, s, mt, sa, ca)
    hx, hy, hp, h1, h2 = _bias(cp, sp, c1, s1, c2, s2, vpsi, v1, v2, xi1, eta1, xi2, eta2,
                               px1, py1, px2, py2, beta2, ml, mc, a, h, rh)
    jj = ml * a * a + jq
    # feet on the soil
    vn0 = sa * vx + ca * vy
    vn1 = vn0 + jnp1 * vpsi + jnt1 * v1
    vn2 = vn0 + jnp2 * vpsi + jnt2 * v2
    ff1, fk1, cg1, de1 = _soil(d1, vn1, dent1, kgd, kun, cgd)
    ff2, fk2, cg2, de2 = _soil(d2, vn2, dent2, kgd, kun, cgd)
    # chassis corners (body points in the plane of symmetry); of each pair of corners (bottom,
    # top) only the lower can touch: the one on the side the chassis leans towards the ground
    uc = _lower_corner(cp, sp, sa, ca, rc)
    dc0, jc0, fc0, kc0, cc0 = _corner(x, y, cp, sp, uc, zb, sa, ca, vx, vy, vpsi, kgd, cgd)
    dc1, jc1, fc1, kc1, cc1 = _corner(x, y, cp, sp, uc, zt, sa, ca, vx, vy, vpsi, kgd, cgd)
    # end stops
    over1, ks1, cs1 = _stop(phi1, v1, phi_end, kend, cend)
    over2, ks2, cs2 = _stop(phi2, v2, phi_end, kend, cend)
    # generalised forces: gravity (-g times M's y column), springs, -h; then the contacts'
    # elastic forces and dampers (split off so that a step can drop a contact that would pull)
    qx0 = -hx
    qy0 = -g * mt - hy
    qp0 = -g * myp - hp
    q10 = -g * my1 - (mk1 + ks1) - h1
    q20 = -g * my2 - 2.0 * (mk2 + ks2) - h2
    cb1 = ch1 + cs1
    cb2 = 2.0 * (ch2 + cs2)
    (fqx, fqy, fqp, fq1, fq2, cxx, cyx, cyy, cpx, cpy, cpp, c1x, c1y, c1p, c11, c2x, c2y, c2p,
     c22) = _contact_terms(fk1, cg1, jnp1, jnt1, fk2, cg2, jnp2, jnt2, kc0, cc0, jc0, kc1, cc1,
                           jc1, sa, ca)
    qx = qx0 + fqx
    qy = qy0 + fqy
    qp = qp0 + fqp
    q1 = q10 + fq1
    q2 = q20 + fq2
    c11 = c11 + cb1
    c22 = c22 + cb2
    return (mxp, myp, mpp, mx1, my1, mp1, mx2, my2, mp2, jj,
            qx, qy, qp, q1, q2,
            cxx, cyx, cyy, cpx, cpy, cpp, c1x, c1y, c1p, c11, c2x, c2y, c2p, c22,
            d1, d2, jnp1, jnt1, jnp2, jnt2, jtp1, jtt1, jtp2, jtt2, jz2,
            ff1, fk1, cg1, de1, ff2, fk2, cg2, de2,
            dc0, jc0, fc0, kc0, cc0, dc1, jc1, fc1, kc1, cc1,
            over1, ks1, cs1, over2, ks2, cs2,
            qx0, qy0, qp0, q10, q20, cb1, cb2,
            ca * fx1 - sa * fy1, ca * fx2 - sa * fy2, xi1, eta1, xi2, eta2)


@nb.njit(**INLINE)
def _contact_terms(fk1, cg1, jnp1, jnt1, fk2, cg2, jnp2, jnt2, kc0, cc0, jc0, kc1, cc1, jc1,
                   sa, ca):
    """The contacts' elastic generalised forces (F J_n^T summed, feet 2-3 twice) and their
    damping matrix (c J_n^T J_n summed; lower triangle, without the hinge dampers)."""
    fn_tot = fk1 + 2.0 * fk2 + kc0 + kc1
    fn_p = fk1 * jnp1 + 2.0 * fk2 * jnp2 + kc0 * jc0 + kc1 * jc1
    g1 = cg1
    g2 = 2.0 * cg2
    s0 = g1 + g2 + cc0 + cc1
    sps = g1 * jnp1 + g2 * jnp2 + cc0 * jc0 + cc1 * jc1
    spp = g1 * jnp1 * jnp1 + g2 * jnp2 * jnp2 + cc0 * jc0 * jc0 + cc1 * jc1 * jc1
    return (sa * fn_tot, ca * fn_tot, fn_p, fk1 * jnt1, 2.0 * fk2 * jnt2,
            sa * sa * s0, sa * ca * s0, ca * ca * s0, sa * sps, ca * sps, spp,
            sa * g1 * jnt1, ca * g1 * jnt1, g1 * jnp1 * jnt1, g1 * jnt1 * jnt1,
            sa * g2 * jnt2, ca * g2 * jnt2, g2 * jnp2 * jnt2, g2 * jnt2 * jnt2)


@nb.njit(**INLINE)
def _constants(p):
    """The constants tuple of :func:`_dynamics` from a parameter row."""
    mc = p[PAR.CHASSIS_MASS]
    ml = p[Par.ML]
    return (mc, ml, p[Par.A], p[Par.JQ], p[PAR.AXIAL_INERTIA], p[PAR.PITCH_INERTIA],
            p[PAR.COM_HEIGHT], p[PAR.HINGE_RADIUS], p[Par.S], mc + 3.0 * ml, p[Par.G],
            p[Par.KGD], p[Par.CGD], p[PAR.UNLOADING_STIFFNESS], p[PAR.SLOPE_SIN],
            p[PAR.SLOPE_COS], p[Par.PHI_END], p[Par.KEND], p[Par.CEND],
            p[PAR.CORNER_RADIUS], p[PAR.CORNER_BOTTOM], p[PAR.CORNER_TOP],
            1.0 / (mc + 3.0 * ml), p[PAR.SLOPE_SIN] / p[PAR.SLOPE_COS])


@_cached
def _trig(st, p):
    """(cos, sin) of the pitch and of both leg angles, libm's (for the non-SIMD paths)."""
    th0 = p[Par.TH0]
    psi = st[STATE.PITCH]
    t1 = th0 + st[STATE.PHI1]
    t2 = th0 + st[STATE.PHI23]
    return (math.cos(psi), math.sin(psi), math.cos(t1), math.sin(t1), math.cos(t2),
            math.sin(t2))


@_cached
def _state_dynamics(st, p, tables, ch1, ch2):
    """:func:`_dynamics` of a state row (libm trig, the spring law of the first core)."""
    cp, sp, c1, s1, c2, s2 = _trig(st, p)
    mk1 = spring_torque(st[STATE.PHI1], p, tables)[0]
    mk2 = spring_torque(st[STATE.PHI23], p, tables)[0]
    return _dynamics(st[STATE.X], st[STATE.Y], st[STATE.VX], st[STATE.VY], st[STATE.VPITCH],
                     st[STATE.VPHI1], st[STATE.VPHI23], cp, sp, c1, s1, c2, s2,
                     st[STATE.PHI1], st[STATE.PHI23], st[STATE.DENT1], st[STATE.DENT23],
                     mk1, mk2, ch1, ch2, _constants(p))


@_cached
def continuous_accelerations(st, p, tables, ch1, ch2, mu_scale):
    """q'' of the continuous model, the feet's normal forces and friction (docs §5).

    ``mu_scale`` multiplies the friction coefficient (0: without friction, as the leapfrog
    start and the energy synchronisation use it; 1: the model, as the scipy reference uses it).
    Friction is the regularised Coulomb law -mu N u / max(|u|, v_tol) of each foot's velocity
    along the ground (2D for legs 2-3). Returns (q''[5], N1, N23, F1, F23t, F23z, corner force).
    """
    r = _state_dynamics(st, p, tables, ch1, ch2)
    (mxp, myp, mpp, mx1, my1, mp1, mx2, my2, mp2, jj, qx, qy, qp, q1, q2,
     cxx, cyx, cyy, cpx, cpy, cpp, c1x, c1y, c1p, c11, c2x, c2y, c2p, c22,
     d1, d2, jnp1, jnt1, jnp2, jnt2, jtp1, jtt1, jtp2, jtt2, jz2,
     ff1, fk1, cg1, de1, ff2, fk2, cg2, de2,
     dc0, jc0, fc0, kc0, cc0, dc1, jc1, fc1, kc1, cc1,
     over1, ks1, cs1, over2, ks2, cs2, qx0, qy0, qp0, q10, q20, cb1, cb2, tf1, tf2, xi1, eta1, xi2,
     eta2) = r
    sa = p[PAR.SLOPE_SIN]
    ca = p[PAR.SLOPE_COS]
    mt = p[PAR.CHASSIS_MASS] + 3.0 * p[Par.ML]
    vx, vy, vp, v1, v2 = (st[STATE.VX], st[STATE.VY], st[STATE.VPITCH], st[STATE.VPHI1],
                          st[STATE.VPHI23])
    vn0 = sa * vx + ca * vy
    n1 = fk1 - cg1 * (vn0 + jnp1 * vp + jnt1 * v1)
    n2 = fk2 - cg2 * (vn0 + jnp2 * vp + jnt2 * v2)
    mu = p[Par.MU] * mu_scale
    vtol = p[Par.VTOL]
    vt0 = ca * vx - sa * vy
    u1 = vt0 + jtp1 * vp + jtt1 * v1
    u2 = vt0 + jtp2 * vp + jtt2 * v2
    u3 = jz2 * v2
    f1 = -mu * n1 * u1 / max(abs(u1), vtol)
    sp2 = math.sqrt(u2 * u2 + u3 * u3)
    f2t = -mu * n2 * u2 / max(sp2, vtol)
    f2z = -mu * n2 * u3 / max(sp2, vtol)
    # damping forces -C v, friction J_t^T D F
    rx = qx - (cxx * vx + cyx * vy + cpx * vp + c1x * v1 + c2x * v2) + ca * (f1 + 2.0 * f2t)
    ry = qy - (cyx * vx + cyy * vy + cpy * vp + c1y * v1 + c2y * v2) - sa * (f1 + 2.0 * f2t)
    rp = qp - (cpx * vx + cpy * vy + cpp * vp + c1p * v1 + c2p * v2) + jtp1 * f1 + 2.0 * jtp2 * f2t
    r1 = q1 - (c1x * vx + c1y * vy + c1p * vp + c11 * v1) + jtt1 * f1
    r2 = q2 - (c2x * vx + c2y * vy + c2p * vp + c22 * v2) + 2.0 * (jtt2 * f2t + jz2 * f2z)
    fac = _ldl5(mt, 0.0, mt, mxp, myp, mpp, mx1, my1, mp1, jj, mx2, my2, mp2, 0.0, 2.0 * jj)
    ax, ay, ap, a1, a2 = _solve5(fac, rx, ry, rp, r1, r2)
    fc = (kc0 - cc0 * (vn0 + jc0 * vp)) + (kc1 - cc1 * (vn0 + jc1 * vp))
    return ax, ay, ap, a1, a2, n1, n2, f1, f2t, f2z, fc


@_cached
def _energy_one(st, p, tables, ch1, ch2, dt):
    """Kinetic, gravitational and elastic energy of one lander (velocity synchronised to the
    positions, ``v + dt/2 a``, as the first core), and the soil's plastic dissipation so far."""
    sync = st.copy()
    if dt != 0.0:
        r = continuous_accelerations(st, p, tables, ch1, ch2, 0.0)
        for k in range(5):
            sync[V0 + k] += 0.5 * dt * r[k]
    cp, sp, c1, s1, c2, s2 = _trig(sync, p)
    (mc, ml, a, jq, iax, ic, h, rh, s, mt, g, kgd, cgd, kun, sa, ca, phi_end, kend, cend,
     rc, zb, zt, imt, ta) = _constants(p)
    geo = _geometry(sync[STATE.X], sync[STATE.Y], cp, sp, c1, s1, c2, s2, ml, mc, a, jq, iax, ic,
                    h, rh, s, mt, sa, ca)
    mxp, myp, mpp, mx1, my1, mp1, mx2, my2, mp2 = geo[:9]
    d1, d2 = geo[9], geo[10]
    xi1, eta1, xi2, eta2 = geo[20], geo[21], geo[22], geo[23]
    jj = ml * a * a + jq
    vx, vy, vp, v1, v2 = (sync[STATE.VX], sync[STATE.VY], sync[STATE.VPITCH], sync[STATE.VPHI1],
                          sync[STATE.VPHI23])
    kinetic = 0.5 * (mt * (vx * vx + vy * vy) + mpp * vp * vp + jj * v1 * v1 + 2.0 * jj * v2 * v2)
    kinetic += (mxp * vx + myp * vy) * vp + (mx1 * vx + my1 * vy + mp1 * vp) * v1
    kinetic += (mx2 * vx + my2 * vy + mp2 * vp) * v2
    y = sync[STATE.Y]
    gravity = g * (mc * (y + h * cp) + ml * ((y + xi1 * sp + eta1 * cp)
                                             + 2.0 * (y + xi2 * sp + eta2 * cp)))
    elastic = spring_torque(sync[STATE.PHI1], p, tables)[1]
    elastic += 2.0 * spring_torque(sync[STATE.PHI23], p, tables)[1]
    for k, w in ((STATE.PHI1, 1.0), (STATE.PHI23, 2.0)):
        elastic += w * laws.end_stop_potential(sync[k] - phi_end, kend)
    plastic = 0.0
    for d, dent, w in ((d1, sync[STATE.DENT1], 1.0), (d2, sync[STATE.DENT23], 2.0)):
        f_free, _, _, dent_e = _soil(d, 0.0, dent, kgd, kun, cgd)
        elastic += w * f_free * f_free / (2.0 * kun) if f_free > 0.0 else 0.0
        plastic += w * 0.5 * (kgd - kgd * kgd / kun) * dent_e * dent_e
    x = sync[STATE.X]
    uc = _lower_corner(cp, sp, sa, ca, rc)
    for zc in (zb, zt):
        dc = _corner(x, y, cp, sp, uc, zc, sa, ca, 0.0, 0.0, 0.0, kgd, cgd)[0]
        elastic += laws.ground_potential(dc, kgd)
    return kinetic, gravity, elastic, plastic


@_cached
def energy_batch(state, params, tables, controls, dt, out):
    """(N, 4): kinetic, gravitational and elastic energy [J] of each lander, and the energy its
    plastic soil has dissipated so far. ``dt``: the step the state was advanced with (0 for a
    state whose velocity is exact); ``controls`` (N, N_CONTROLS) the hinge damping in force."""
    for i in range(state.shape[0]):
        e = _energy_one(state[i], params[i], tables, controls[i, CONTROL.DAMPING1],
                        controls[i, CONTROL.DAMPING23], dt)
        for k in range(4):
            out[i, k] = e[k]


@_cached
def start_leapfrog(state, params, tables, controls, dt):
    """Turn exact initial velocities into the half-step velocities the integrator stores."""
    for i in range(state.shape[0]):
        r = continuous_accelerations(state[i], params[i], tables, controls[i, CONTROL.DAMPING1],
                                     controls[i, CONTROL.DAMPING23], 0.0)
        for k in range(5):
            state[i, V0 + k] -= 0.5 * dt * r[k]


@_cached
def accelerations_batch(state, params, tables, controls, mu_scale, out):
    """(N, 11): :func:`continuous_accelerations` of each lander (for references and tests)."""
    for i in range(state.shape[0]):
        r = continuous_accelerations(state[i], params[i], tables, controls[i, CONTROL.DAMPING1],
                                     controls[i, CONTROL.DAMPING23], mu_scale)
        for k in range(11):
            out[i, k] = r[k]


@nb.njit(**INLINE)
def _observe(x, y, cp, sp, c1, s1, c2, s2, vx, vy, vp, cst):
    """The landing's observables of one configuration (docs §7): the chassis CoM's height above
    the ground plane and its normal velocity, the feet's distances, the stability margin along the
    slope and the chassis corners' lowest distance. Velocities: the chassis CoM's (its squared
    speed, so that the substep needs no square root)."""
    (mc, ml, a, jq, iax, ic, h, rh, s, mt, g, kgd, cgd, kun, sa, ca, phi_end, kend, cend,
     rc, zb, zt, imt, ta) = cst
    cx = x - h * sp
    cy = y + h * cp
    n_c = sa * cx + ca * cy
    vcx = vx - h * vp * cp
    vcy = vy - h * vp * sp
    vn_c = sa * vcx + ca * vcy
    speed2 = vcx * vcx + vcy * vcy
    # total centre of mass (in-plane; legs 2-3 counted twice)
    xi1 = rh + a * c1
    eta1 = a * s1
    xi2 = _C2 * (rh + a * c2)
    eta2 = a * s2
    lx = (xi1 + 2.0 * xi2) * cp - (eta1 + 2.0 * eta2) * sp
    ly = (xi1 + 2.0 * xi2) * sp + (eta1 + 2.0 * eta2) * cp
    gx = x + (mc * (-h * sp) + ml * lx) / mt
    gy = y + (mc * (h * cp) + ml * ly) / mt
    # feet, and where the vertical through each point meets the ground, along the slope
    f1x, f1y, f2x, f2y, d1, d2 = _feet(x, y, cp, sp, c1, s1, c2, s2, rh, s, sa, ca)[4:]
    ta = sa / ca
    s_g = (ca * gx - sa * gy) + ta * (sa * gx + ca * gy)
    s_1 = (ca * f1x - sa * f1y) + ta * d1
    s_2 = (ca * f2x - sa * f2y) + ta * d2
    lo = s_1 if s_1 < s_2 else s_2
    hi = s_2 if s_1 < s_2 else s_1
    m_lo = s_g - lo
    m_hi = hi - s_g
    margin = m_lo if m_lo < m_hi else m_hi
    # chassis corners: the lowest
    uc = _lower_corner(cp, sp, sa, ca, rc)
    db = sa * (x + uc * cp - zb * sp) + ca * (y + uc * sp + zb * cp)
    dt_ = sa * (x + uc * cp - zt * sp) + ca * (y + uc * sp + zt * cp)
    dmin = db if db < dt_ else dt_
    t_g = ca * gx - sa * gy  # the total CoM along the slope (downhill positive)
    return n_c, vn_c, speed2, d1, d2, margin, dmin, t_g


@_cached
def geometry_batch(state, params, out):
    """(N, N_OBS): the observables of :func:`_observe` (columns :data:`OBS`) for each lander's
    state (libm trig)."""
    for i in range(state.shape[0]):
        st = state[i]
        p = params[i]
        cp, sp, c1, s1, c2, s2 = _trig(st, p)
        n_c, vn_c, speed2, d1, d2, margin, dmin, t_g = _observe(
            st[STATE.X], st[STATE.Y], cp, sp, c1, s1, c2, s2, st[STATE.VX], st[STATE.VY],
            st[STATE.VPITCH], _constants(p))
        out[i, OBS.NC] = n_c
        out[i, OBS.VN_C] = vn_c
        out[i, OBS.SPEED] = math.sqrt(speed2)
        out[i, OBS.D1] = d1
        out[i, OBS.D2] = d2
        out[i, OBS.MARGIN] = margin
        out[i, OBS.DMIN] = dmin
        out[i, OBS.T_G] = t_g


# ------------------------------------------------------------------ the SIMD block loop --
#: Landers integrated together by one call of :func:`run_block` (see the first core, docs/model.md
#: §6: structure-of-arrays scratch, every loop over the landers branch-free so that it vectorises).
BLOCK = 32

_CONST_NAMES = "MC ML A JQ IAX IC H RH S MT G KGD CGD KUN SA CA PHI_END KEND CEND RC ZB ZT IMT TA"
_N_CONST = len(_CONST_NAMES.split())
#: Scratch rows of one block: the state and accumulator rows in their own order, the trig of the
#: three angles, the per-lander constants and what one loop of a substep hands to the next.
R = _layout("R", " ".join(
    [f"S_{n}" for n in STATE.__members__] + [f"A_{n}" for n in ACC.__members__]
    + "CP SP C1 S1 C2 S2 BIG".split() + _CONST_NAMES.split()
    + "MU VTOL TH0 CODE PRE KLIN F ROW0 INV_H END_EXCESS M0 CH1 CH2 R1 R2 VSET2 WSET".split()
    + "DRUM1 DRUM2 MK1 MK2 NC VFX VFY VFP VF1 VF2 PEAK_MAG2".split()
    + "O_NC O_D1 O_D2 O_MARGIN O_DMIN O_SPEED2".split()))
_N_ROWS = len(R)
_S0 = int(R.S_X)  # the state rows start here, in STATE's order
_A0 = int(R.A_T)  # the accumulator rows, in ACC's order


@nb.njit(**INLINE)
def _consts_sc(sc, j):
    """The constants tuple of :func:`_dynamics` from the scratch block (as :func:`_constants`)."""
    return (sc[R.MC, j], sc[R.ML, j], sc[R.A, j], sc[R.JQ, j], sc[R.IAX, j], sc[R.IC, j],
            sc[R.H, j], sc[R.RH, j], sc[R.S, j], sc[R.MT, j], sc[R.G, j], sc[R.KGD, j],
            sc[R.CGD, j], sc[R.KUN, j], sc[R.SA, j], sc[R.CA, j], sc[R.PHI_END, j],
            sc[R.KEND, j], sc[R.CEND, j], sc[R.RC, j], sc[R.ZB, j], sc[R.ZT, j], sc[R.IMT, j],
            sc[R.TA, j])


@nb.njit(**INLINE)
def _position_metrics(sc, j, n_c, d1, d2, margin, dmin, speed2):
    """Metrics of the state lander ``j`` has reached (at the start of a substep, or at the end
    of a call), from its observables: the chassis CoM's height above the ground ``n_c``, the
    feet's distances, the stability margin, the corners' lowest distance and the payload's
    squared speed. Every update is idempotent, so the state a substep reaches and the next one
    starts from is counted once. Stores ``n_c`` for the substep."""
    phi1 = sc[R.S_PHI1, j]
    phi2 = sc[R.S_PHI23, j]
    vp = sc[R.S_VPITCH, j]
    t = sc[R.A_T, j]
    sc[R.NC, j] = n_c
    inverted = sc[R.A_INVERTED, j] != 0.0
    phi_end = sc[R.PHI_END, j]
    sc[R.A_N_MAX_POST, j] = (n_c if inverted and n_c > sc[R.A_N_MAX_POST, j]
                             else sc[R.A_N_MAX_POST, j])
    sc[R.A_LIFTOFF, j] = 1.0 if inverted and (d1 > 0.0 or d2 > 0.0) else sc[R.A_LIFTOFF, j]
    sc[R.A_PHI1_MAX, j] = phi1 if phi1 > sc[R.A_PHI1_MAX, j] else sc[R.A_PHI1_MAX, j]
    sc[R.A_PHI23_MAX, j] = phi2 if phi2 > sc[R.A_PHI23_MAX, j] else sc[R.A_PHI23_MAX, j]
    first1 = phi1 > phi_end and sc[R.A_BOTTOMED1, j] == 0.0
    sc[R.A_T_BOTTOM1, j] = t if first1 else sc[R.A_T_BOTTOM1, j]
    sc[R.A_BOTTOMED1, j] = 1.0 if first1 else sc[R.A_BOTTOMED1, j]
    first2 = phi2 > phi_end and sc[R.A_BOTTOMED23, j] == 0.0
    sc[R.A_T_BOTTOM23, j] = t if first2 else sc[R.A_T_BOTTOM23, j]
    sc[R.A_BOTTOMED23, j] = 1.0 if first2 else sc[R.A_BOTTOMED23, j]
    sc[R.A_N_MIN, j] = n_c if n_c < sc[R.A_N_MIN, j] else sc[R.A_N_MIN, j]
    crash = dmin <= 0.0 and sc[R.A_CRASHED, j] == 0.0
    sc[R.A_T_CRASH, j] = t if crash else sc[R.A_T_CRASH, j]
    sc[R.A_CRASHED, j] = 1.0 if crash else sc[R.A_CRASHED, j]
    apsi = abs(sc[R.S_PITCH, j])
    avp = abs(vp)
    sc[R.A_PITCH_MAX, j] = apsi if apsi > sc[R.A_PITCH_MAX, j] else sc[R.A_PITCH_MAX, j]
    sc[R.A_PITCH_RATE_MAX, j] = (avp if avp > sc[R.A_PITCH_RATE_MAX, j]
                                 else sc[R.A_PITCH_RATE_MAX, j])
    sc[R.A_MARGIN_MIN, j] = margin if margin < sc[R.A_MARGIN_MIN, j] else sc[R.A_MARGIN_MIN, j]
    # tip-over: standing on a foot, the CoM's vertical beyond the support and moving further out
    # (docs §7); in the air the margin says nothing about tipping
    on_ground = d1 < 0.0 or d2 < 0.0
    tips = (on_ground and margin < 0.0 and margin < sc[R.A_MARGIN_LAST, j]
            and sc[R.A_TIPPED, j] == 0.0)
    sc[R.A_T_TIP, j] = t if tips else sc[R.A_T_TIP, j]
    sc[R.A_TIPPED, j] = 1.0 if tips else sc[R.A_TIPPED, j]
    sc[R.A_MARGIN_LAST, j] = margin
    unsettled = speed2 >= sc[R.VSET2, j] or avp >= sc[R.WSET, j]
    sc[R.A_T_UNSETTLED, j] = t if unsettled else sc[R.A_T_UNSETTLED, j]


@nb.njit(**INLINE)
def _observed_metrics(sc, j):
    """:func:`_position_metrics` of lander ``j``'s state, its observables computed afresh."""
    n_c, vn_c, speed2, d1, d2, margin, dmin, t_g = _observe(
        sc[R.S_X, j], sc[R.S_Y, j], sc[R.CP, j], sc[R.SP, j], sc[R.C1, j], sc[R.S1, j],
        sc[R.C2, j], sc[R.S2, j], sc[R.S_VX, j], sc[R.S_VY, j], sc[R.S_VPITCH, j],
        _consts_sc(sc, j))
    _position_metrics(sc, j, n_c, d1, d2, margin, dmin, speed2)


@nb.njit(**INLINE)
def _rotate(c, s, d):
    """(cos, sin) of an angle turned by the small angle ``d`` (7th-order series, exact to 1e-17
    for |d| < 0.02; larger turns are flagged and recomputed)."""
    d2 = d * d
    cd = 1.0 - d2 * (0.5 - d2 * (1.0 / 24.0 - d2 * (1.0 / 720.0)))
    sd = d * (1.0 - d2 * (1.0 / 6.0 - d2 * (1.0 / 120.0 - d2 * (1.0 / 5040.0))))
    return c * cd - s * sd, s * cd + c * sd


@nb.njit(**INLINE)
def _solve3(b00, b01, b02, b10, b11, b12, b20, b21, b22, r0, r1, r2):
    """x of the 3x3 system B x = r (Cramer's rule; B is close to the identity here)."""
    m00 = b11 * b22 - b12 * b21
    m01 = b02 * b21 - b01 * b22
    m02 = b01 * b12 - b02 * b11
    inv = 1.0 / (b00 * m00 + b10 * m01 + b20 * m02)
    m10 = b12 * b20 - b10 * b22
    m11 = b00 * b22 - b02 * b20
    m12 = b02 * b10 - b00 * b12
    m20 = b10 * b21 - b11 * b20
    m21 = b01 * b20 - b00 * b21
    m22 = b00 * b11 - b01 * b10
    return ((m00 * r0 + m01 * r1 + m02 * r2) * inv, (m10 * r0 + m11 * r1 + m12 * r2) * inv,
            (m20 * r0 + m21 * r1 + m22 * r2) * inv)


@nb.njit(**INLINE)
def _friction_residual(u1, u2, u3, u1s, u2s, u3s, w11, w12, w13, w22, w23, w33, mun1, mun2,
                       vtol, dt):
    """The implicit friction equations at the feet's velocities ``u`` after the step (docs §6):
    the residual ``G = u - u* - dt W D F(u)`` of the regularised law ``F = -mu N u / max(|u|,
    v_tol)`` (foot 1 along t; feet 2-3 in 2D, D = diag(1, 2, 2)), its squared norm, and the
    Newton step ``-(I + dt W D K)^-1 G`` with ``K = -dF/du``. The norm counts feet 2-3 twice
    (the three feet's residuals, as the 3D model sums them)."""
    s1 = abs(u1)
    q1 = s1 if s1 > vtol else vtol
    s2 = math.sqrt(u2 * u2 + u3 * u3)
    q2 = s2 if s2 > vtol else vtol
    c1 = mun1 / q1 if mun1 > 0.0 else 0.0
    c2 = mun2 / q2 if mun2 > 0.0 else 0.0
    f1 = -c1 * u1
    f2 = -c2 * u2
    f3 = -c2 * u3
    g1 = u1 - u1s - dt * (w11 * f1 + 2.0 * (w12 * f2 + w13 * f3))
    g2 = u2 - u2s - dt * (w12 * f1 + 2.0 * (w22 * f2 + w23 * f3))
    g3 = u3 - u3s - dt * (w13 * f1 + 2.0 * (w23 * f2 + w33 * f3))
    # K: foot 1 a damper inside the band, nothing while it slides (its force is constant);
    # feet 2-3 the isotropic damper inside the band, only across the sliding direction outside
    k11 = c1 if s1 < vtol else 0.0
    sliding = s2 >= vtol
    inv2 = 1.0 / (s2 * s2) if sliding else 0.0
    a22 = c2 * (1.0 - u2 * u2 * inv2)
    a23 = -c2 * u2 * u3 * inv2
    a33 = c2 * (1.0 - u3 * u3 * inv2)
    b02 = 2.0 * dt
    d1, e12, e13 = dt * w11 * k11, b02 * (w12 * a22 + w13 * a23), b02 * (w12 * a23 + w13 * a33)
    e21, e22, e23 = dt * w12 * k11, b02 * (w22 * a22 + w23 * a23), b02 * (w22 * a23 + w23 * a33)
    e31, e32, e33 = dt * w13 * k11, b02 * (w23 * a22 + w33 * a23), b02 * (w23 * a23 + w33 * a33)
    x1, x2, x3 = _solve3(1.0 + d1, e12, e13, e21, 1.0 + e22, e23, e31, e32, 1.0 + e33,
                         -g1, -g2, -g3)
    return g1 * g1 + 2.0 * (g2 * g2 + g3 * g3), x1, x2, x3, f1, f2, f3


@nb.njit(**INLINE)
def _newton_step(b, u1s, u2s, u3s, w11, w12, w13, w22, w23, w33, mun1, mun2, vtol, dt):
    """One Newton iteration of the implicit friction from ``b`` = (the iterate, its step, the
    best forces so far and their residual): the next iterate, its step, and the best forces."""
    n1_, n2_, n3_, x1, x2, x3, f1, f2, f3, r_best = b
    n1_ = n1_ + x1
    n2_ = n2_ + x2
    n3_ = n3_ + x3
    r, x1, x2, x3, g1_, g2_, g3_ = _friction_residual(
        n1_, n2_, n3_, u1s, u2s, u3s, w11, w12, w13, w22, w23, w33, mun1, mun2, vtol, dt)
    better = r < r_best
    return (n1_, n2_, n3_, x1, x2, x3, g1_ if better else f1, g2_ if better else f2,
            g3_ if better else f3, r if better else r_best)


@nb.njit(**INLINE)
def _solve5_last(f, b4):
    """Solve L D L^T x = b4 e_4 (the unit vector of the last coordinate, varphi_23)."""
    l10, l20, l21, l30, l31, l32, l40, l41, l42, l43, i0, i1, i2, i3, i4 = f
    x4 = b4 * i4
    x3 = -l43 * x4
    x2 = -l32 * x3 - l42 * x4
    x1 = -l21 * x2 - l31 * x3 - l41 * x4
    x0 = -l10 * x1 - l20 * x2 - l30 * x3 - l40 * x4
    return x0, x1, x2, x3, x4


@nb.njit(**INLINE)
def _may_rub(sc, j):
    """Whether lander ``j`` may have friction at a foot in this substep: a friction coefficient
    and a foot below the ground plane (the feet's distances as :func:`_geometry` computes them;
    a foot at or above the plane has no normal force, so no friction, whatever its velocity)."""
    d1, d2 = _feet(sc[R.S_X, j], sc[R.S_Y, j], sc[R.CP, j], sc[R.SP, j], sc[R.C1, j],
                   sc[R.S1, j], sc[R.C2, j], sc[R.S2, j], sc[R.RH, j], sc[R.S, j], sc[R.SA, j],
                   sc[R.CA, j])[8:]
    return sc[R.MU, j] != 0.0 and (d1 < 0.0 or d2 < 0.0)


@_cached
def run_block(lo, hi, state, acc, params, tables, controls, active, n_substeps, dt):
    """Advance landers ``lo`` to ``hi - 1`` (at most BLOCK of them) by ``n_substeps`` steps.

    ``controls`` (N, N_CONTROLS): hinge damping of leg 1 and of each of legs 2-3 [N m s/rad],
    ratchets engaged (non-zero) for leg 1 and for legs 2-3. An empty ``active`` means every
    lander; landers not active, or gone non-finite, are computed with the others but left as they
    were. A lander's numbers do not depend on the block it is in (as the first core).
    """
    m = hi - lo
    if m < 0 or m > BLOCK:
        raise ValueError("run_block: hi - lo must lie in [0, BLOCK]")
    sc = np.empty((_N_ROWS, BLOCK))
    n_table = tables.shape[2]
    flat = tables.ravel()
    for j in range(m):
        i = lo + j
        for k in range(N_STATE):
            sc[_S0 + k, j] = state[i, k]
        for k in range(N_ACC):
            sc[_A0 + k, j] = acc[i, k]
        mag = acc[i, ACC.PEAK_ACC_MAG]
        sc[R.PEAK_MAG2, j] = mag * mag if mag > 0.0 else mag  # tracked squared (no sqrt per step)
        p = params[i]
        cst = _constants(p)
        for k in range(_N_CONST):
            sc[R.MC + k, j] = cst[k]
        row = int(p[Par.TABLE])
        sc[R.MU, j] = p[Par.MU]
        sc[R.VTOL, j] = p[Par.VTOL]
        sc[R.TH0, j] = p[Par.TH0]
        sc[R.CODE, j] = p[Par.SPRING]
        sc[R.PRE, j] = laws.preload_amplitude(p[Par.M0])
        sc[R.KLIN, j] = p[Par.K]
        sc[R.F, j] = p[Par.F]
        sc[R.ROW0, j] = row * 2 * n_table
        sc[R.INV_H, j] = 1.0 / p[Par.TABLE_DPHI]
        sc[R.END_EXCESS, j] = tables[row, 0, n_table - 1] - p[Par.M0]
        sc[R.M0, j] = p[Par.M0]
        sc[R.CH1, j] = controls[i, CONTROL.DAMPING1]
        sc[R.CH2, j] = controls[i, CONTROL.DAMPING23]
        sc[R.R1, j] = 1.0 if controls[i, CONTROL.RATCHET1] != 0.0 else 0.0
        sc[R.R2, j] = 1.0 if controls[i, CONTROL.RATCHET23] != 0.0 else 0.0
        sc[R.VSET2, j] = p[PAR.SETTLE_SPEED] * p[PAR.SETTLE_SPEED]
        sc[R.WSET, j] = p[PAR.SETTLE_RATE]
    # (cos, sin) of the pitch and both leg angles, in SIMD; libm's where an angle is huge
    for j in range(m):
        psi = sc[R.S_PITCH, j]
        t1 = sc[R.TH0, j] + sc[R.S_PHI1, j]
        t2 = sc[R.TH0, j] + sc[R.S_PHI23, j]
        cp, sp = laws.cos_sin(psi)
        c1, s1 = laws.cos_sin(t1)
        c2, s2 = laws.cos_sin(t2)
        sc[R.CP, j] = cp
        sc[R.SP, j] = sp
        sc[R.C1, j] = c1
        sc[R.S1, j] = s1
        sc[R.C2, j] = c2
        sc[R.S2, j] = s2
        small = (abs(psi) <= laws.SINCOS_MAX_ARG and abs(t1) <= laws.SINCOS_MAX_ARG
                 and abs(t2) <= laws.SINCOS_MAX_ARG)
        sc[R.BIG, j] = 0.0 if small else 1.0  # (NaN included)
    inv_dt = 1.0 / dt
    for _ in range(n_substeps):
        # libm's (cos, sin) where the last step turned too far for the series; the drum table
        # lookups of both legs (gathers, kept out of the SIMD loops), as the first core
        for j in range(m):
            if sc[R.BIG, j] != 0.0:
                _libm_trig(sc, j)
            for leg in range(2):
                # read only by the drum (VRD), and by it only while the leg is deflected
                phi = sc[R.S_PHI1 + leg, j]
                drum = sc[R.CODE, j] == laws.SPRING_VRD and phi > 0.0
                sc[R.DRUM1 + leg, j] = laws.drum_excess(
                    phi * sc[R.INV_H, j], flat, int(sc[R.ROW0, j]), n_table, sc[R.M0, j],
                    sc[R.END_EXCESS, j]) if drum else 0.0
        for j in range(m):
            code = sc[R.CODE, j]
            pre = sc[R.PRE, j]
            klin = sc[R.KLIN, j]
            f = sc[R.F, j]
            phi1 = sc[R.S_PHI1, j]
            phi2 = sc[R.S_PHI23, j]
            sc[R.MK1, j] = laws.spring_select(code, phi1, klin * phi1,
                                              laws.preload_torque(phi1, pre, f), sc[R.DRUM1, j])
            sc[R.MK2, j] = laws.spring_select(code, phi2, klin * phi2,
                                              laws.preload_torque(phi2, pre, f), sc[R.DRUM2, j])
        # friction acts only through a foot in the ground (docs §6): a block whose feet are all
        # above it (or without friction) takes the kick without the friction's solve
        friction = False
        for j in range(m):
            friction = friction or _may_rub(sc, j)
        if friction:
            for j in range(m):
                _kick(sc, j, dt, True)
        else:
            for j in range(m):
                _kick(sc, j, dt, False)
        for j in range(m):  # the metrics of the state reached, from the kick's geometry
            _position_metrics(sc, j, sc[R.O_NC, j], sc[R.O_D1, j], sc[R.O_D2, j],
                              sc[R.O_MARGIN, j], sc[R.O_DMIN, j], sc[R.O_SPEED2, j])
        for j in range(m):
            _substep_drift(sc, j, dt, inv_dt)
    for j in range(m):
        if sc[R.BIG, j] != 0.0:
            _libm_trig(sc, j)
    for j in range(m):
        i = lo + j
        if (active.size and active[i] == 0) or acc[i, ACC.NONFINITE] != 0.0:
            continue
        _observed_metrics(sc, j)  # the state the last substep reached
        mag2 = sc[R.PEAK_MAG2, j]
        sc[R.A_PEAK_ACC_MAG, j] = math.sqrt(mag2) if mag2 > 0.0 else mag2
        finite = True
        for k in range(N_STATE):
            state[i, k] = sc[_S0 + k, j]
            finite = finite and math.isfinite(sc[_S0 + k, j])
        for k in range(N_ACC):
            acc[i, k] = sc[_A0 + k, j]
        if not finite:
            acc[i, ACC.NONFINITE] = 1.0  # frozen from now on; the caller raises


@nb.njit(**INLINE)
def _libm_trig(sc, j):
    cp, sp = laws.cos_sin_any(sc[R.S_PITCH, j])
    c1, s1 = laws.cos_sin_any(sc[R.TH0, j] + sc[R.S_PHI1, j])
    c2, s2 = laws.cos_sin_any(sc[R.TH0, j] + sc[R.S_PHI23, j])
    sc[R.CP, j] = cp
    sc[R.SP, j] = sp
    sc[R.C1, j] = c1
    sc[R.S1, j] = s1
    sc[R.C2, j] = c2
    sc[R.S2, j] = s2


@nb.njit(**INLINE)
def _implicit_friction(wx, wy, wp, w1, w2, fac, sa, ca, fk1, cg1, fk2, cg2, jnp1, jnt1,
                       jnp2, jnt2, jtp1, jtt1, jtp2, jtt2, jz2, mu, vtol, dt):
    """Coulomb friction at the feet, implicit (docs §6), on the damped step's velocities
    ``w`` (``fac``: the factors of M + dt C): the velocities after it and the friction
    forces (foot 1 along the ground, each of feet 2-3 along it and out of the plane)."""
    # Coulomb friction, implicit (docs §6): the feet's velocities along the ground after the
    # step, u = u* + dt W D F, with the law linearised at a sliding predictor's speed
    vn0 = sa * wx + ca * wy
    mun1 = mu * (fk1 - cg1 * (vn0 + jnp1 * wp + jnt1 * w1))
    mun2 = mu * (fk2 - cg2 * (vn0 + jnp2 * wp + jnt2 * w2))
    za0, za1, za2, za3, za4 = _solve5(fac, ca, -sa, jtp1, jtt1, 0.0)  # (M + dt C)^-1 J_t^T
    zb0, zb1, zb2, zb3, zb4 = _solve5(fac, ca, -sa, jtp2, 0.0, jtt2)
    zc0, zc1, zc2, zc3, zc4 = _solve5_last(fac, jz2)
    w11 = ca * za0 - sa * za1 + jtp1 * za2 + jtt1 * za3
    w12 = ca * zb0 - sa * zb1 + jtp1 * zb2 + jtt1 * zb3
    w13 = ca * zc0 - sa * zc1 + jtp1 * zc2 + jtt1 * zc3
    w22 = ca * zb0 - sa * zb1 + jtp2 * zb2 + jtt2 * zb4
    w23 = ca * zc0 - sa * zc1 + jtp2 * zc2 + jtt2 * zc4
    w33 = jz2 * zc4
    vt0 = ca * wx - sa * wy
    u1s = vt0 + jtp1 * wp + jtt1 * w1
    u2s = vt0 + jtp2 * wp + jtt2 * w2
    u3s = jz2 * w2
    sg1 = 1.0 if u1s > 0.0 else -1.0
    nrm = math.sqrt(u2s * u2s + u3s * u3s)
    inv_n = 1.0 / nrm if nrm > 0.0 else 0.0
    e2t = u2s * inv_n
    e2z = u3s * inv_n
    g1 = -mun1 * sg1
    g2t = -mun2 * e2t
    g2z = -mun2 * e2z
    pr1 = u1s + dt * (w11 * g1 + 2.0 * (w12 * g2t + w13 * g2z))
    pr2 = u2s + dt * (w12 * g1 + 2.0 * (w22 * g2t + w23 * g2z))
    pr3 = u3s + dt * (w13 * g1 + 2.0 * (w23 * g2t + w33 * g2z))
    sp1 = sg1 * pr1
    sp2 = e2t * pr2 + e2z * pr3
    q1s = sp1 if sp1 > vtol else vtol
    q2s = sp2 if sp2 > vtol else vtol
    inv12 = 1.0 / (q1s * q2s)  # one division for both coefficients
    k1 = mun1 * q2s * inv12 if mun1 > 0.0 else 0.0
    k2 = mun2 * q1s * inv12 if mun2 > 0.0 else 0.0
    dk1 = dt * k1
    dk2 = 2.0 * dt * k2
    u1, u2, u3 = _solve3(1.0 + w11 * dk1, w12 * dk2, w13 * dk2,
                         w12 * dk1, 1.0 + w22 * dk2, w23 * dk2,
                         w13 * dk1, w23 * dk2, 1.0 + w33 * dk2, u1s, u2s, u3s)
    # Newton's method on the implicit law from the linearised solution (exact for one foot in
    # 1D, first order with several feet or a 2D foot): of its iterates the one with the
    # smallest residual, so that the iteration can only improve on the linearisation
    r_best, x1, x2, x3, f1, f2t, f2z = _friction_residual(
        u1, u2, u3, u1s, u2s, u3s, w11, w12, w13, w22, w23, w33, mun1, mun2, vtol, dt)
    # (unrolled: a loop here keeps the compiler from vectorising the kick over the landers)
    b = (u1, u2, u3, x1, x2, x3, f1, f2t, f2z, r_best)
    b = _newton_step(b, u1s, u2s, u3s, w11, w12, w13, w22, w23, w33, mun1, mun2, vtol, dt)
    b = _newton_step(b, u1s, u2s, u3s, w11, w12, w13, w22, w23, w33, mun1, mun2, vtol, dt)
    b = _newton_step(b, u1s, u2s, u3s, w11, w12, w13, w22, w23, w33, mun1, mun2, vtol, dt)
    f1, f2t, f2z = b[6], b[7], b[8]
    h1 = dt * f1
    h2 = 2.0 * dt * f2t
    h3 = 2.0 * dt * f2z
    wx = wx + za0 * h1 + zb0 * h2 + zc0 * h3
    wy = wy + za1 * h1 + zb1 * h2 + zc1 * h3
    wp = wp + za2 * h1 + zb2 * h2 + zc2 * h3
    w1 = w1 + za3 * h1 + zb3 * h2 + zc3 * h3
    w2 = w2 + za4 * h1 + zb4 * h2 + zc4 * h3
    return wx, wy, wp, w1, w2, f1, f2t, f2z

@nb.njit(**INLINE)
def _ratchets(wx, wy, wp, w1, w2, r1, r2, mxp, myp, mpp, mx1, my1, mp1, mx2, my2, mp2, jj,
              jj2, imt):
    """The ratchets' impulses on the velocities ``w`` (``r1``, ``r2``: engaged on leg 1, on
    legs 2-3; docs §6 step 4): the velocities after them and the impulses (lambda_1, lambda_23)."""
    inv_sch = 1.0 / (mpp - (mxp * mxp + myp * myp) * imt)
    z1p = (mp1 - (mxp * mx1 + myp * my1) * imt) * inv_sch  # M_oo^-1 M_o,phi1
    z1x = (mx1 - mxp * z1p) * imt
    z1y = (my1 - myp * z1p) * imt
    z2p = (mp2 - (mxp * mx2 + myp * my2) * imt) * inv_sch
    z2x = (mx2 - mxp * z2p) * imt
    z2y = (my2 - myp * z2p) * imt
    s11 = jj - (mx1 * z1x + my1 * z1y + mp1 * z1p)
    s12 = -(mx1 * z2x + my1 * z2y + mp1 * z2p)
    s22 = jj2 - (mx2 * z2x + my2 * z2y + mp2 * z2p)
    det_s = s11 * s22 - s12 * s12
    inv3 = 1.0 / (det_s * s11 * s22)  # one division for the three reciprocals below
    inv_s = inv3 * s11 * s22
    k11 = s22 * inv_s  # (M^-1)_phi,phi = S^-1
    k12 = -s12 * inv_s
    k22 = s11 * inv_s
    la1 = -w1 * det_s * (inv3 * det_s * s11)  # -w1 / k11 = -w1 det / s22
    la2 = -w2 * det_s * (inv3 * det_s * s22)  # -w2 / k22 = -w2 det / s11
    lb1 = -(s11 * w1 + s12 * w2)
    lb2 = -(s12 * w1 + s22 * w2)
    free = (not r1 or w1 >= 0.0) and (not r2 or w2 >= 0.0)
    only1 = r1 and la1 > 0.0 and (not r2 or w2 + k12 * la1 >= 0.0)
    only2 = r2 and la2 > 0.0 and (not r1 or w1 + k12 * la2 >= 0.0)
    both = r1 and r2 and lb1 > 0.0 and lb2 > 0.0
    lam1 = 0.0 if free else (la1 if only1 else (0.0 if only2 else (lb1 if both else 0.0)))
    lam2 = 0.0 if free else (0.0 if only1 else (la2 if only2 else (lb2 if both else 0.0)))
    held1 = lam1 > 0.0
    held2 = lam2 > 0.0
    dv1 = k11 * lam1 + k12 * lam2
    dv2 = k12 * lam1 + k22 * lam2
    wx = wx - (z1x * dv1 + z2x * dv2)
    wy = wy - (z1y * dv1 + z2y * dv2)
    wp = wp - (z1p * dv1 + z2p * dv2)
    w1 = 0.0 if held1 else w1 + dv1
    w2 = 0.0 if held2 else w2 + dv2
    return wx, wy, wp, w1, w2, lam1, lam2

@nb.njit(**INLINE)
def _kick(sc, j, dt, friction):
    """The kick of one substep: implicit damping, implicit friction, the ratchets, the ledger."""
    x = sc[R.S_X, j]
    y = sc[R.S_Y, j]
    vx = sc[R.S_VX, j]
    vy = sc[R.S_VY, j]
    vp = sc[R.S_VPITCH, j]
    v1 = sc[R.S_VPHI1, j]
    v2 = sc[R.S_VPHI23, j]
    cp = sc[R.CP, j]
    sp = sc[R.SP, j]
    sa = sc[R.SA, j]
    ca = sc[R.CA, j]
    mt = sc[R.MT, j]
    imt = sc[R.IMT, j]
    ch1 = sc[R.CH1, j]
    ch2 = sc[R.CH2, j]
    kend = sc[R.KEND, j]
    cst = _consts_sc(sc, j)
    (mxp, myp, mpp, mx1, my1, mp1, mx2, my2, mp2, jj, qx, qy, qp, q1, q2,
     cxx, cyx, cyy, cpx, cpy, cpp, c1x, c1y, c1p, c11, c2x, c2y, c2p, c22,
     d1, d2, jnp1, jnt1, jnp2, jnt2, jtp1, jtt1, jtp2, jtt2, jz2,
     ff1, fk1, cg1, de1, ff2, fk2, cg2, de2,
     dc0, jc0, fc0, kc0, cc0, dc1, jc1, fc1, kc1, cc1,
     over1, ks1, cs1, over2, ks2, cs2, qx0, qy0, qp0, q10, q20, cb1, cb2, tf1, tf2, xi1, eta1,
     xi2, eta2) = _dynamics(
        x, y, vx, vy, vp, v1, v2, cp, sp, sc[R.C1, j], sc[R.S1, j], sc[R.C2, j], sc[R.S2, j],
        sc[R.S_PHI1, j], sc[R.S_PHI23, j], sc[R.S_DENT1, j], sc[R.S_DENT23, j], sc[R.MK1, j],
        sc[R.MK2, j], ch1, ch2, cst)
    sc[R.S_DENT1, j] = de1
    sc[R.S_DENT23, j] = de2
    # the observables of the state reached, for its metrics (docs §7), from its geometry
    h = sc[R.H, j]
    ta = sc[R.TA, j]
    xs = xi1 + 2.0 * xi2
    es = eta1 + 2.0 * eta2
    ml_imt = sc[R.ML, j] * imt
    mch = sc[R.MC, j] * h * imt
    gx = x + ml_imt * (xs * cp - es * sp) - mch * sp
    gy = y + ml_imt * (xs * sp + es * cp) + mch * cp
    s_g = (ca * gx - sa * gy) + ta * (sa * gx + ca * gy)
    s_1 = tf1 + ta * d1
    s_2 = tf2 + ta * d2
    m_lo = s_g - (s_1 if s_1 < s_2 else s_2)
    m_hi = (s_2 if s_1 < s_2 else s_1) - s_g
    vcx = vx - h * vp * cp
    vcy = vy - h * vp * sp
    sc[R.O_NC, j] = sa * (x - h * sp) + ca * (y + h * cp)
    sc[R.O_D1, j] = d1
    sc[R.O_D2, j] = d2
    sc[R.O_MARGIN, j] = m_lo if m_lo < m_hi else m_hi
    sc[R.O_DMIN, j] = dc0 if dc0 < dc1 else dc1
    sc[R.O_SPEED2, j] = vcx * vcx + vcy * vcy
    # No adhesion (docs §6 step 2): a contact that pulled at the end of the last step (its damper
    # outpulling its spring) is off in this one, so that no foot stays held to the ground
    pulled1 = sc[R.A_PULLED1, j] != 0.0
    pulled2 = sc[R.A_PULLED23, j] != 0.0
    fk1 = 0.0 if pulled1 else fk1
    cg1 = 0.0 if pulled1 else cg1
    fk2 = 0.0 if pulled2 else fk2
    cg2 = 0.0 if pulled2 else cg2
    jj2 = 2.0 * jj
    mv0 = mt * vx + mxp * vp + mx1 * v1 + mx2 * v2
    mv1 = mt * vy + myp * vp + my1 * v1 + my2 * v2
    mv2 = mxp * vx + myp * vy + mpp * vp + mp1 * v1 + mp2 * v2
    mv3 = mx1 * vx + my1 * vy + mp1 * vp + jj * v1
    mv4 = mx2 * vx + my2 * vy + mp2 * vp + jj2 * v2
    # (M + dt C) v* = M v + dt Q: damping implicit, everything else explicit
    (fqx, fqy, fqp, fq1, fq2, cxx, cyx, cyy, cpx, cpy, cpp, c1x, c1y, c1p, c11, c2x, c2y, c2p,
     c22) = _contact_terms(fk1, cg1, jnp1, jnt1, fk2, cg2, jnp2, jnt2, kc0, cc0, jc0, kc1, cc1,
                           jc1, sa, ca)
    fac = _ldl5(mt + dt * cxx, dt * cyx, mt + dt * cyy, mxp + dt * cpx, myp + dt * cpy,
                mpp + dt * cpp, mx1 + dt * c1x, my1 + dt * c1y, mp1 + dt * c1p,
                jj + dt * (c11 + cb1), mx2 + dt * c2x, my2 + dt * c2y, mp2 + dt * c2p, 0.0,
                jj2 + dt * (c22 + cb2))
    wx, wy, wp, w1, w2 = _solve5(fac, mv0 + dt * (qx0 + fqx), mv1 + dt * (qy0 + fqy),
                                 mv2 + dt * (qp0 + fqp), mv3 + dt * (q10 + fq1),
                                 mv4 + dt * (q20 + fq2))
    # Coulomb friction, implicit (docs §6), where the block has a foot that may carry it: for
    # a lander whose feet are all off the ground it adds exactly nothing (forces of 0)
    if friction:
        wx, wy, wp, w1, w2, f1, f2t, f2z = _implicit_friction(
            wx, wy, wp, w1, w2, fac, sa, ca, fk1, cg1, fk2, cg2, jnp1, jnt1, jnp2, jnt2, jtp1,
            jtt1, jtp2, jtt2, jz2, sc[R.MU, j], sc[R.VTOL, j], dt)
    else:
        f1 = f2t = f2z = 0.0
    # the velocities every damper and the ground saw (after friction, before the ratchets)
    vn0 = sa * wx + ca * wy
    vnd1 = vn0 + jnp1 * wp + jnt1 * w1
    vnd2 = vn0 + jnp2 * wp + jnt2 * w2
    n1 = fk1 - cg1 * vnd1
    n2 = fk2 - cg2 * vnd2
    vndc0 = vn0 + jc0 * wp
    vndc1 = vn0 + jc1 * wp
    fn_all = n1 + 2.0 * n2 + (kc0 - cc0 * vndc0) + (kc1 - cc1 * vndc1)
    wd1 = w1
    wd2 = w2
    # The ratchets: a leg may compress but never turn back while its ratchet is engaged
    # (varphi' >= 0). Constraint impulses on the two deflections alone, M dv = E lam, with
    # M^-1 E from the Schur complement of the chassis block; the 2x2 LCP by enumeration.
    # (a lander with neither ratchet engaged skips it: its impulses are 0)
    r1 = sc[R.R1, j] != 0.0
    r2 = sc[R.R2, j] != 0.0
    if r1 or r2:
        wx, wy, wp, w1, w2, lam1, lam2 = _ratchets(wx, wy, wp, w1, w2, r1, r2, mxp, myp, mpp, mx1,
                                                   my1, mp1, mx2, my2, mp2, jj, jj2, imt)
    else:
        lam1 = lam2 = 0.0
    # Energy ledger (as the first core): each dissipative force's work with the mean of the
    # velocities before and after the kick, which is exactly its share of the kinetic change
    mx = 0.5 * (vx + wx)
    my = 0.5 * (vy + wy)
    mp = 0.5 * (vp + wp)
    m1 = 0.5 * (v1 + w1)
    m2 = 0.5 * (v2 + w2)
    sc[R.A_W_HINGE, j] += (ch1 * wd1 * m1 + 2.0 * ch2 * wd2 * m2) * dt
    ws1 = cs1 * wd1 * m1 * dt if ks1 > 0.0 else -kend * over1 * m1 * dt
    ws2 = cs2 * wd2 * m2 * dt if ks2 > 0.0 else -kend * over2 * m2 * dt
    sc[R.A_W_STOP, j] += (ws1 if over1 > 0.0 else 0.0) + 2.0 * (ws2 if over2 > 0.0 else 0.0)
    mn0 = sa * mx + ca * my
    mn1 = mn0 + jnp1 * mp + jnt1 * m1
    mn2 = mn0 + jnp2 * mp + jnt2 * m2
    wg1 = cg1 * vnd1 * mn1 * dt if fk1 > 0.0 else ff1 * mn1 * dt
    wg2 = cg2 * vnd2 * mn2 * dt if fk2 > 0.0 else ff2 * mn2 * dt
    sc[R.A_W_GROUND, j] += (wg1 if ff1 > 0.0 else 0.0) + 2.0 * (wg2 if ff2 > 0.0 else 0.0)
    mt0 = ca * mx - sa * my
    sc[R.A_W_FRICTION, j] += -(f1 * (mt0 + jtp1 * mp + jtt1 * m1)
                             + 2.0 * (f2t * (mt0 + jtp2 * mp + jtt2 * m2) + f2z * jz2 * m2)) * dt
    sc[R.A_W_RATCHET, j] += -(lam1 * m1 + lam2 * m2)
    wb = 0.0
    for dc, jc, fc, kc, cc, vndc in ((dc0, jc0, fc0, kc0, cc0, vndc0),
                                     (dc1, jc1, fc1, kc1, cc1, vndc1)):
        mnc = mn0 + jc * mp
        wc = cc * vndc * mnc * dt if kc > 0.0 else fc * mnc * dt
        wb += wc if dc < 0.0 else 0.0
    sc[R.A_W_BODY, j] += wb
    sc[R.VFX, j] = wx
    sc[R.VFY, j] = wy
    sc[R.VFP, j] = wp
    sc[R.VF1, j] = w1
    sc[R.VF2, j] = w2
    sc[R.A_FN, j] = fn_all
    sc[R.A_FN1, j] = n1
    sc[R.A_FN23, j] = n2
    nmax = n1 if n1 > n2 else n2
    sc[R.A_PEAK_FN, j] = nmax if nmax > sc[R.A_PEAK_FN, j] else sc[R.A_PEAK_FN, j]
    sc[R.A_PULLED1, j] = 1.0 if n1 < 0.0 else 0.0
    sc[R.A_PULLED23, j] = 1.0 if n2 < 0.0 else 0.0


@nb.njit(**INLINE)
def _substep_drift(sc, j, dt, inv_dt):
    """The payload's acceleration over the substep, E_d and the inversion point; the drift."""
    vx = sc[R.S_VX, j]
    vy = sc[R.S_VY, j]
    vp = sc[R.S_VPITCH, j]
    wx = sc[R.VFX, j]
    wy = sc[R.VFY, j]
    wp = sc[R.VFP, j]
    w1 = sc[R.VF1, j]
    w2 = sc[R.VF2, j]
    sa = sc[R.SA, j]
    ca = sc[R.CA, j]
    cp = sc[R.CP, j]
    sp = sc[R.SP, j]
    h = sc[R.H, j]
    t = sc[R.A_T, j]
    inverted = sc[R.A_INVERTED, j] != 0.0
    # the chassis CoM C = O + h e_u: a_C = a_O - psi'' h e_r - psi'^2 h e_u (psi'^2 as the
    # product of the two half-step rates), along the ground's normal n and in magnitude
    ax = (wx - vx) * inv_dt
    ay = (wy - vy) * inv_dt
    al = (wp - vp) * inv_dt
    om2 = vp * wp
    acx = ax - al * h * cp + om2 * h * sp
    acy = ay - al * h * sp - om2 * h * cp
    a_n = sa * acx + ca * acy
    a_mag2 = acx * acx + acy * acy
    sc[R.A_ACC, j] = a_n
    sc[R.A_PEAK_DEC, j] = a_n if a_n > sc[R.A_PEAK_DEC, j] else sc[R.A_PEAK_DEC, j]
    sc[R.PEAK_MAG2, j] = a_mag2 if a_mag2 > sc[R.PEAK_MAG2, j] else sc[R.PEAK_MAG2, j]
    sc[R.A_PEAK_DEC_STROKE, j] = (a_n if not inverted and a_n > sc[R.A_PEAK_DEC_STROKE, j]
                                  else sc[R.A_PEAK_DEC_STROKE, j])
    # E_d of Eq 28: the ground's normal force times the payload's normal displacement while it
    # moves towards the ground (the inversion step as in the first core)
    vn_start = sa * (vx - h * vp * cp) + ca * (vy - h * vp * sp)
    vn_end = sa * (wx - h * wp * cp) + ca * (wy - h * wp * sp)
    moving_down = vn_end < 0.0
    fn = sc[R.A_FN, j]
    e_d = -fn * 0.5 * (vn_start + vn_end) * dt if moving_down else -fn * 0.5 * vn_start * dt
    sc[R.A_ED, j] += 0.0 if inverted else e_d
    inverts = not inverted and not moving_down
    sc[R.A_T_INV, j] = t if inverts else sc[R.A_T_INV, j]
    sc[R.A_N_INV, j] = sc[R.NC, j] if inverts else sc[R.A_N_INV, j]
    sc[R.A_N_MAX_POST, j] = sc[R.NC, j] if inverts else sc[R.A_N_MAX_POST, j]
    sc[R.A_INVERTED, j] = 1.0 if inverted or inverts else 0.0
    # drift, and (cos, sin) of the three angles rotated instead of recomputed
    dpsi = dt * wp
    d1 = dt * w1
    d2 = dt * w2
    sc[R.S_X, j] += dt * wx
    sc[R.S_Y, j] += dt * wy
    sc[R.S_PITCH, j] += dpsi
    sc[R.S_PHI1, j] += d1
    sc[R.S_PHI23, j] += d2
    sc[R.S_VX, j] = wx
    sc[R.S_VY, j] = wy
    sc[R.S_VPITCH, j] = wp
    sc[R.S_VPHI1, j] = w1
    sc[R.S_VPHI23, j] = w2
    sc[R.A_T, j] = t + dt
    cp, sp = _rotate(cp, sp, dpsi)
    c1, s1 = _rotate(sc[R.C1, j], sc[R.S1, j], d1)
    c2, s2 = _rotate(sc[R.C2, j], sc[R.S2, j], d2)
    sc[R.CP, j] = cp
    sc[R.SP, j] = sp
    sc[R.C1, j] = c1
    sc[R.S1, j] = s1
    sc[R.C2, j] = c2
    sc[R.S2, j] = s2
    small = -0.02 < dpsi < 0.02 and -0.02 < d1 < 0.02 and -0.02 < d2 < 0.02
    sc[R.BIG, j] = 0.0 if small else 1.0


@_cached
def _step_serial(state, acc, params, tables, controls, active, n_substeps, dt):
    n = state.shape[0]
    for lo in range(0, n, BLOCK):
        run_block(lo, min(lo + BLOCK, n), state, acc, params, tables, controls, active,
                  n_substeps, dt)


@cached_njit(laws, layout, K, parallel=True)
def _step_parallel(state, acc, params, tables, controls, active, n_substeps, dt):
    n = state.shape[0]
    for b in nb.prange((n + BLOCK - 1) // BLOCK):
        lo = b * BLOCK
        run_block(lo, min(lo + BLOCK, n), state, acc, params, tables, controls, active,
                  n_substeps, dt)


#: Batches of more than this many blocks use the multi-threaded loop (identical results).
PARALLEL_THRESHOLD = 2 * BLOCK

EVERY = np.zeros(0, dtype=np.bool_)  # the ``active`` that means every lander


def step_batch(state, acc, params, tables, controls, n_substeps: int, dt: float,
               active: np.ndarray = EVERY) -> None:
    """Advance every (active) lander by ``n_substeps`` steps of ``dt`` seconds, in place.

    ``state`` (N, N_STATE), ``acc`` (N, N_ACC), ``params`` (N, N_PARAMS), ``tables`` (D, 2, G),
    ``controls`` (N, N_CONTROLS), all float64. A lander whose state goes non-finite is frozen and
    flagged in ``acc[:, ACC.NONFINITE]``; the caller turns that into an error.
    """
    fn = _step_parallel if state.shape[0] > PARALLEL_THRESHOLD else _step_serial
    fn(state, acc, params, tables, controls, active, int(n_substeps), float(dt))


#: Extra states of the scipy reference after the 12 of STATE: the dissipated energies and E_d.
REF = IntEnum("REF", "W_HINGE W_GROUND W_FRICTION W_STOP W_BODY ED", start=N_STATE)
N_REF = N_STATE + len(REF)
#: What :func:`reference_rhs` reports besides the derivative (the payload's normal acceleration
#: and its magnitude, the largest foot force, the total normal force).
REF_OUT = IntEnum("REF_OUT", "ACC_N ACC_MAG FN_MAX FN_TOTAL", start=0)
N_REF_OUT = len(REF_OUT)


@_cached
def reference_rhs(x, p, tables, ch1, ch2, dxdt, extra):
    """The continuous model's derivative of the reference's extended state ``x`` (N_REF,): q', q'',
    the dents' growth, the dissipation rates and E_d's rate (docs §9). ``extra`` (len(REF_OUT),)."""
    r = _state_dynamics(x, p, tables, ch1, ch2)
    (mxp, myp, mpp, mx1, my1, mp1, mx2, my2, mp2, jj, qx, qy, qp, q1, q2,
     cxx, cyx, cyy, cpx, cpy, cpp, c1x, c1y, c1p, c11, c2x, c2y, c2p, c22,
     d1, d2, jnp1, jnt1, jnp2, jnt2, jtp1, jtt1, jtp2, jtt2, jz2,
     ff1, fk1, cg1, de1, ff2, fk2, cg2, de2,
     dc0, jc0, fc0, kc0, cc0, dc1, jc1, fc1, kc1, cc1,
     over1, ks1, cs1, over2, ks2, cs2, qx0, qy0, qp0, q10, q20, cb1, cb2, tf1, tf2, xi1, eta1, xi2,
     eta2) = r
    sa = p[PAR.SLOPE_SIN]
    ca = p[PAR.SLOPE_COS]
    h = p[PAR.COM_HEIGHT]
    mt = p[PAR.CHASSIS_MASS] + 3.0 * p[Par.ML]
    kend = p[Par.KEND]
    vx, vy, vp, v1, v2 = (x[STATE.VX], x[STATE.VY], x[STATE.VPITCH], x[STATE.VPHI1],
                          x[STATE.VPHI23])
    vn0 = sa * vx + ca * vy
    vn1 = vn0 + jnp1 * vp + jnt1 * v1
    vn2 = vn0 + jnp2 * vp + jnt2 * v2
    n1 = fk1 - cg1 * vn1
    n2 = fk2 - cg2 * vn2
    mu = p[Par.MU]
    vtol = p[Par.VTOL]
    vt0 = ca * vx - sa * vy
    u1 = vt0 + jtp1 * vp + jtt1 * v1
    u2 = vt0 + jtp2 * vp + jtt2 * v2
    u3 = jz2 * v2
    f1 = -mu * n1 * u1 / max(abs(u1), vtol) if n1 > 0.0 else 0.0
    sp2 = math.sqrt(u2 * u2 + u3 * u3)
    f2t = -mu * n2 * u2 / max(sp2, vtol) if n2 > 0.0 else 0.0
    f2z = -mu * n2 * u3 / max(sp2, vtol) if n2 > 0.0 else 0.0
    rx = qx - (cxx * vx + cyx * vy + cpx * vp + c1x * v1 + c2x * v2) + ca * (f1 + 2.0 * f2t)
    ry = qy - (cyx * vx + cyy * vy + cpy * vp + c1y * v1 + c2y * v2) - sa * (f1 + 2.0 * f2t)
    rp = qp - (cpx * vx + cpy * vy + cpp * vp + c1p * v1 + c2p * v2) + jtp1 * f1 + 2.0 * jtp2 * f2t
    r1 = q1 - (c1x * vx + c1y * vy + c1p * vp + c11 * v1) + jtt1 * f1
    r2 = q2 - (c2x * vx + c2y * vy + c2p * vp + c22 * v2) + 2.0 * (jtt2 * f2t + jz2 * f2z)
    fac = _ldl5(mt, 0.0, mt, mxp, myp, mpp, mx1, my1, mp1, jj, mx2, my2, mp2, 0.0, 2.0 * jj)
    ax, ay, ap, a1, a2 = _solve5(fac, rx, ry, rp, r1, r2)
    for k in range(5):
        dxdt[k] = x[V0 + k]
    dxdt[STATE.VX] = ax
    dxdt[STATE.VY] = ay
    dxdt[STATE.VPITCH] = ap
    dxdt[STATE.VPHI1] = a1
    dxdt[STATE.VPHI23] = a2
    # a dent deepens while the foot presses further into it
    dxdt[STATE.DENT1] = -vn1 if -d1 >= x[STATE.DENT1] and vn1 < 0.0 else 0.0
    dxdt[STATE.DENT23] = -vn2 if -d2 >= x[STATE.DENT23] and vn2 < 0.0 else 0.0
    dxdt[REF.W_HINGE] = ch1 * v1 * v1 + 2.0 * ch2 * v2 * v2
    ws1 = (ks1 + cs1 * v1 - kend * over1) * v1 if over1 > 0.0 else 0.0
    ws2 = (ks2 + cs2 * v2 - kend * over2) * v2 if over2 > 0.0 else 0.0
    dxdt[REF.W_STOP] = ws1 + 2.0 * ws2
    wg1 = -(n1 - ff1) * vn1 if ff1 > 0.0 else 0.0
    wg2 = -(n2 - ff2) * vn2 if ff2 > 0.0 else 0.0
    dxdt[REF.W_GROUND] = wg1 + 2.0 * wg2
    dxdt[REF.W_FRICTION] = -(f1 * u1 + 2.0 * (f2t * u2 + f2z * u3))
    wb = 0.0
    fn_c = 0.0
    for dc, jc, fc, kc, cc in ((dc0, jc0, fc0, kc0, cc0), (dc1, jc1, fc1, kc1, cc1)):
        vnc = vn0 + jc * vp
        nc = kc - cc * vnc
        fn_c += nc
        wb += -(nc - fc) * vnc if dc < 0.0 else 0.0
    dxdt[REF.W_BODY] = wb
    fn_total = n1 + 2.0 * n2 + fn_c
    cp = math.cos(x[STATE.PITCH])
    spn = math.sin(x[STATE.PITCH])
    vn_c = sa * (vx - h * vp * cp) + ca * (vy - h * vp * spn)
    dxdt[REF.ED] = -fn_total * vn_c
    acx = ax - ap * h * cp + vp * vp * h * spn
    acy = ay - ap * h * spn - vp * vp * h * cp
    extra[REF_OUT.ACC_N] = sa * acx + ca * acy
    extra[REF_OUT.ACC_MAG] = math.sqrt(acx * acx + acy * acy)
    extra[REF_OUT.FN_MAX] = n1 if n1 > n2 else n2
    extra[REF_OUT.FN_TOTAL] = fn_total


@_cached
def reference_samples(xs, p, tables, ch1, ch2, out):
    """:func:`reference_rhs`'s extra outputs at many states ``xs`` (T, N_REF) into ``out``."""
    dxdt = np.empty(N_REF)
    extra = np.empty(N_REF_OUT)
    for i in range(xs.shape[0]):
        reference_rhs(xs[i], p, tables, ch1, ch2, dxdt, extra)
        for k in range(extra.size):
            out[i, k] = extra[k]
