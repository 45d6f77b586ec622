"""The constitutive laws of the landing model, each written once (docs/model.md §§4-6).

Every law takes and returns float scalars (the drum lookup also reads its table), has no
branches (each ``if`` is a select) and is inlined into its caller, so that a caller's loop over
landers stays free of reference counting and compiles to SIMD code. The cores of the package (the
one-third lander of :mod:`vrd_gym.physics.kernel`, the planar lander) call these functions for
their forces and energies. Names and signatures are stable; units in the docstrings.

==============================  ===============================================================
``atan(x)``                     arctan, branch-free (Cephes), within 1 ulp of libm's
``cos_sin(x)``                  (cos x, sin x), branch-free (Cephes), for abs(x) <= SINCOS_MAX_ARG
``cos_sin_any(x)``              the same for any x (libm's beyond SINCOS_MAX_ARG)
``preload_amplitude(m0)``       (2/pi) M_0 of Eqs 26-27
``preload_torque(phi, a, f)``   a atan(f varphi): the preload's torque (a = preload_amplitude)
``preload_potential(phi, a, f)``  its integral from 0
``spring_select(code, phi, linear, preload, drum)``  M_k of spring model ``code`` from its parts
``drum_excess(x, table, base, n, m0, end)``          drum torque above M_0 (table lookup)
``drum_excess_integral(phi, x, h, table, base, n, m0)``  its integral from 0
``ground_contact(yp, vyp, k, c)``   ground spring-damper at the foot: (elastic force, damping)
``ground_normal_force(fk, cg, vyp)``  the normal force those parts apply
``ground_potential(yp, k)``     its elastic energy
``end_stop(over, vphi, k, c)``  end stop beyond the full stroke: (elastic torque, damping)
``end_stop_potential(over, k)`` its elastic energy
``damping_matrix(c, cs, cg, jy)``  C of the generalised damping force -C q' (hinge, stop, ground)
``coulomb_friction(mu_n, v, vtol, dtw)``  tangential foot force, implicit over a step
``kinetic_energy(mt, mla, j, cth, vy, vphi)``  T of the leg-and-chassis pair
``gravity_potential(mtg, mlga, y, sth)``       its gravitational energy
==============================  ===============================================================
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from .jit import INLINE

__all__ = [
    "SINCOS_MAX_ARG",
    "SPRING_LINEAR",
    "SPRING_PRELOADED",
    "SPRING_VRD",
    "SPRING_VRD_EQ27",
    "TWO_OVER_PI",
    "atan",
    "cos_sin",
    "cos_sin_any",
    "coulomb_friction",
    "damping_matrix",
    "drum_excess",
    "drum_excess_integral",
    "end_stop",
    "end_stop_potential",
    "gravity_potential",
    "ground_contact",
    "ground_normal_force",
    "ground_potential",
    "kinetic_energy",
    "preload_amplitude",
    "preload_potential",
    "preload_torque",
    "spring_select",
]

TWO_OVER_PI = 2.0 / math.pi

# ------------------------------------------------------------------- branch-free libm --
# Cephes' atan (S. L. Moshier), within 1 ulp of libm's over the whole real line, written
# branch-free so that it vectorises; every spring law of the package uses it.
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


@nb.njit(**INLINE)
def atan(x):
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


@nb.njit(**INLINE)
def cos_sin(x):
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


@nb.njit(**INLINE)
def cos_sin_any(x):
    """(cos x, sin x) for any x: :func:`cos_sin` where it is accurate, libm's beyond."""
    if abs(x) <= SINCOS_MAX_ARG:
        return cos_sin(x)
    return math.cos(x), math.sin(x)


# ---------------------------------------------------------------------- spring (Sec 3.3) --
#: Spring model codes (a parameter row holds them as floats): docs/model.md §4.
SPRING_VRD = 0.0  # (D) the synthesised drum, its preload engaging as in Eq 26
SPRING_VRD_EQ27 = 1.0  # (D) Eq 27, linear below rest
SPRING_LINEAR = 2.0  # (A) Eq 25
SPRING_PRELOADED = 3.0  # (B)/(C) Eq 26 (k = 0 for the zero-stiffness variant)


@nb.njit(**INLINE)
def preload_amplitude(m0):
    """(2/pi) M_0 [N m]: the amplitude of the preload's arctan in Eqs 26-27."""
    return TWO_OVER_PI * m0


@nb.njit(**INLINE)
def preload_torque(phi, amplitude, f):
    """(2/pi) M_0 arctan(f varphi) of Eqs 26-27 [N m]; ``amplitude`` = (2/pi) M_0, ``f`` [1/rad]."""
    return amplitude * atan(f * phi)


@nb.njit(**INLINE)
def preload_potential(phi, amplitude, f):
    """The integral of :func:`preload_torque` from 0 to varphi [J]."""
    fp = f * phi
    return amplitude * (phi * atan(fp) - math.log1p(fp * fp) / (2.0 * f))


@nb.njit(**INLINE)
def spring_select(code, phi, linear, preload, drum):
    """M_k(varphi) of spring model ``code`` from its parts: ``linear`` k varphi, ``preload``
    (2/pi) M_0 atan(f varphi) and ``drum`` the synthesised drum's torque above M_0 (read only by
    the drum, for varphi > 0). Applied to the parts' integrals it gives the potential V_k."""
    # (A) Eq 25, and Eq 27 below rest; (B)/(C) Eq 26 and (D) Eq 27; (D) the synthesised drum:
    # the preload engages as in Eq 26, then the drum's own torque (one expression: selects)
    only_linear = (code == SPRING_LINEAR) | ((code == SPRING_VRD_EQ27) & (phi < 0.0))
    with_drum = preload + drum if phi > 0.0 else preload
    return linear if only_linear else (preload + linear if code != SPRING_VRD else with_drum)


@nb.njit(**INLINE)
def drum_excess(x, table, base, n, m0, end_excess):
    """The synthesised drum's torque above its preload M_0 [N m], linearly interpolated.

    ``x`` is the deflection in table nodes (varphi / node spacing); the drum's torque at its
    ``n`` nodes is ``table[base:base + n]``; ``end_excess`` = torque at the last node - M_0,
    which the drum holds beyond the stroke (where the end stop acts). Any x gives a valid
    index (NaN and x < 0 read the first cell; the spring laws read the drum only for x > 0).
    """
    x_last = float(n - 1)
    xc = x if x < x_last else x_last  # (NaN goes to x_last: the index stays valid)
    xc = xc if xc > 0.0 else 0.0
    k = int(xc)
    k = k if k < n - 2 else n - 2
    d0 = table[base + k]
    return end_excess if x >= x_last else d0 - m0 + (table[base + k + 1] - d0) * (x - k)


@nb.njit(**INLINE)
def drum_excess_integral(phi, x, h, table, base, n, m0):
    """The integral of :func:`drum_excess` from 0 to ``phi`` > 0 [J], exact for its linear
    interpolation: ``table[base + n:base + 2 n]`` holds it at the nodes (spacing ``h`` [rad],
    ``x`` = phi / h)."""
    beyond = x >= n - 1.0
    k = int(x) if not beyond else n - 2
    d0 = table[base + k]
    slope = table[base + k + 1] - d0
    w = x - k
    dh = w * h
    inside = table[base + n + k] + (d0 - m0) * dh + 0.5 * slope * w * dh
    last = table[base + n - 1] - m0
    return table[base + 2 * n - 1] + last * (phi - (n - 1) * h) if beyond else inside


# ------------------------------------------------------ ground and end stop (Eq 24, §4) --
@nb.njit(**INLINE)
def ground_contact(yp, vyp, k, c):
    """The ground under the foot (Eq 24, interpreted): a spring-damper that pushes but never
    pulls. ``yp`` foot height [m] (< 0: in the ground), ``vyp`` its velocity [m/s], ``k``
    [N/m], ``c`` [N s/m]. Returns (elastic force, damping in force) [N, N s/m]: the normal
    force is ``fk - cg vyp``; where the damper would pull, the foot leaves faster than the
    ground recovers and no force acts (both 0)."""
    fk_free = -k * yp
    contact = yp < 0.0 and fk_free - c * vyp > 0.0
    fk = fk_free if contact else 0.0
    cg = c if contact else 0.0
    return fk, cg


@nb.njit(**INLINE)
def ground_normal_force(fk, cg, vyp):
    """The ground's normal force on the foot [N] from :func:`ground_contact`'s parts at foot
    velocity ``vyp`` [m/s]."""
    return fk - cg * vyp


@nb.njit(**INLINE)
def ground_potential(yp, k):
    """Elastic energy of the ground spring at foot height ``yp`` [J]."""
    return 0.5 * k * yp * yp if yp < 0.0 else 0.0


@nb.njit(**INLINE)
def end_stop(over, vphi, k, c):
    """The end stop beyond the full stroke (our addition, docs/model.md §4): a stiff
    spring-damper that pushes only. ``over`` = varphi - Delta beta [rad], ``vphi`` [rad/s],
    ``k`` [N m/rad], ``c`` [N m s/rad]. Returns (elastic torque, damping in force)."""
    ks_free = k * over
    stop = over > 0.0 and ks_free + c * vphi > 0.0
    ks = ks_free if stop else 0.0
    cs = c if stop else 0.0
    return ks, cs


@nb.njit(**INLINE)
def end_stop_potential(over, k):
    """Elastic energy of the end stop ``over`` rad beyond the full stroke [J]."""
    return 0.5 * k * over * over if over > 0.0 else 0.0


@nb.njit(**INLINE)
def damping_matrix(c_hinge, cs, cg, jy):
    """The damping matrix C (generalised force -C q' on q = (y, varphi)): the hinge damper
    ``c_hinge`` (M_c = -c varphi', Eq 18 read with the leg angle) and the end stop's ``cs`` on
    varphi, the ground damper ``cg`` at the foot, whose height moves as y' + jy varphi'.
    Returns (C_11, C_12, C_22)."""
    return cg, cg * jy, c_hinge + cs + cg * jy * jy


@nb.njit(**INLINE)
def coulomb_friction(mu_n, v, vtol, dtw):
    """Coulomb friction at the foot (Eq 24, interpreted): -mu F_n sign(v), falling linearly to
    zero inside the band |v| < vtol [m/s]. ``mu_n`` = mu F_n [N], ``v`` the foot's tangential
    velocity without friction [m/s].

    Implicit over a step: ``dtw`` = dt / (the foot's effective mass along the ground) [s/kg],
    and the velocity *after* the step decides the force, so a sliding foot stops exactly instead
    of chattering. ``dtw = 0`` gives the continuous law ``-mu F_n sat(v / vtol)``.
    """
    sgn = 1.0 if v > 0.0 else -1.0
    sliding = (v - dtw * mu_n * sgn) * sgn >= vtol
    ft = -mu_n * sgn if sliding else -mu_n * v / (vtol + dtw * mu_n)
    return ft if mu_n > 0.0 else 0.0


# -------------------------------------------------------------------------- energies --
@nb.njit(**INLINE)
def kinetic_energy(mt, mla, j, cth, vy, vphi):
    """T = 1/2 M_t y'^2 + m_l a cos(theta) y' varphi' + 1/2 J varphi'^2 [J] (docs/model.md §5);
    ``mt`` = M_t, ``mla`` = m_l a, ``j`` = J, ``cth`` = cos(theta)."""
    return 0.5 * (mt * vy * vy + 2.0 * mla * cth * vy * vphi + j * vphi * vphi)


@nb.njit(**INLINE)
def gravity_potential(mtg, mlga, y, sth):
    """M_t g y + m_l g a sin(theta) [J]; ``mtg`` = M_t g, ``mlga`` = m_l g a."""
    return mtg * y + mlga * sth
