"""The compiled fixed-step integrator of the one-third lander (Sec 3.2; derivation:
docs/model.md).

Generalised coordinates ``q = (y, varphi)``: ``y`` the hinge (chassis) height above the ground
[m], ``varphi`` the leg deflection from its rest angle [rad] (``theta = theta_0 + varphi``).
The equations of motion (Lagrange)::

    [M_t           m_l a cos(th)] [y''  ]   [-M_t g + F_n + m_l a sin(th) varphi'^2               ]
    [m_l a cos(th) J            ] [phi''] = [-m_l g a cos(th) - M_k - M_stop - c varphi' + tau_foot]

with ``M_t = m/3 + m_l``, ``J = m_l a^2 + I_Q``, ``tau_foot = s (F_n cos th - F_t sin th)``.
The constitutive laws (spring, drum, ground, end stop, friction, energies) are those of
:mod:`vrd_gym.physics.laws`.

The integrator is semi-implicit (symplectic) Euler: velocities are advanced with the forces of
the current state, positions with the new velocities. Started with a half kick, this is the
leapfrog (Stormer-Verlet) scheme with the velocity stored at half steps, second order for the
smooth conservative part. Coulomb friction is applied implicitly within the step (closed form,
so it never chatters), and the ratchet is an impulsive one-way constraint ``varphi' >= 0``.

The state lives in arrays of shape (N, 4) (columns :class:`State`) and every lander carries its
own parameter row (:class:`Par`) and accumulator row (:class:`Acc`), so the same code serves one
lander and a batch of any size. :func:`run_block` integrates up to ``BLOCK`` landers at once: it
copies them into a structure-of-arrays scratch block and runs each substep as a branch-free loop
over the landers, which the compiler vectorises (SIMD); a single lander runs the same loop with a
block of one.
"""

from __future__ import annotations

import math
from collections import namedtuple
from enum import auto
from typing import Any

import numba as nb
import numpy as np

from . import laws, layout, threads
from .jit import INLINE, JIT, cached_njit
from .layout import Layout, legacy_names

__all__ = [
    "ACC",
    "BLOCK",
    "N_ACC",
    "N_PARAMS",
    "PAR",
    "SPRING_CODES",
    "Acc",
    "Ctrl",
    "Energy",
    "Par",
    "State",
    "energy_batch",
    "run_block",
    "step_batch",
    "step_blocks",
    "step_ctrl",
]

_cached = cached_njit(laws, layout)  # the laws are inlined: a change of them recompiles


class Par(Layout):
    """The parameter row of a lander (built by :func:`vrd_gym.physics.model.pack_params`)."""

    MC = auto()  # m/3, chassis mass per leg [kg]
    ML = auto()  # m_l [kg]
    A = auto()  # hinge to leg CoM [m]
    JQ = auto()  # leg inertia about its CoM [kg m^2]
    S = auto()  # leg length s [m]
    TH0 = auto()  # rest angle theta_0 [rad]
    PHI_END = auto()  # full-stroke deflection Delta beta [rad]
    KGD = auto()  # ground stiffness [N/m]
    CGD = auto()  # ground damping [N s/m]
    MU = auto()  # Coulomb friction coefficient
    VTOL = auto()  # friction velocity tolerance [m/s]
    G = auto()  # gravity [m/s^2]
    SPRING = auto()  # spring model code (SPRING_CODES)
    M0 = auto()  # preload torque M_0 [N m]
    K = auto()  # spring rate [N m/rad]
    F = auto()  # preload sharpness f [1/rad]
    KEND = auto()  # end-stop stiffness [N m/rad]
    CEND = auto()  # end-stop damping [N m s/rad]
    TABLE = auto()  # row of the drum-torque table
    TABLE_DPHI = auto()  # its node spacing [rad]


class Acc(Layout):
    """The accumulator row of a lander: time, running metrics and energy ledger."""

    T = auto()  # time since touchdown [s]
    PEAK_DEC = auto()  # max kinematic y_G'' over the run [m/s^2]
    PEAK_DEC_STROKE = auto()  # max y_G'' from touchdown to the inversion point
    PEAK_SF = auto()  # max specific force y_G'' + g (the payload accelerometer)
    INVERTED = auto()  # 1 once the chassis has stopped moving down
    T_INV = auto()  # time of the inversion point since touchdown
    Y_INV = auto()  # y_S: chassis height at the inversion point
    ED = auto()  # E_d of Eq 28 up to the inversion point [J]
    W_HINGE = auto()  # energy dissipated by the hinge damper [J]
    W_GROUND = auto()  # by the ground damper (and the no-pull clamp)
    W_FRICTION = auto()  # by Coulomb friction
    W_STOP = auto()  # by the end-stop damping
    W_RATCHET = auto()  # by ratchet impulses
    PHI_MAX = auto()  # max leg deflection
    BOTTOMED = auto()  # 1 once the leg has passed its full stroke
    Y_MAX_POST = auto()  # max chassis height after the inversion point
    CRASHED = auto()  # 1 once the chassis (hinge) reached the ground
    ACC = auto()  # y_G'' over the last substep
    FN = auto()  # ground normal force in the last substep [N]
    NONFINITE = auto()  # 1 if the state stopped being finite (then frozen)
    Y_MIN = auto()  # min chassis height
    PEAK_FN = auto()  # max ground normal force [N]
    T_BOTTOM = auto()  # time of the first bottom-out (since touchdown), -1 if none
    LIFTOFF = auto()  # 1 once the foot has left the ground after the inversion
    COS_TH = auto()  # cos of the leg angle theta at the end of the last call
    SIN_TH = auto()  # sin of it


class State(Layout):
    """The state row of a lander."""

    Y = auto()  # hinge (chassis) height y [m]
    VY = auto()  # y' [m/s] (the integrator stores it at half steps)
    PHI = auto()  # leg deflection varphi [rad]
    VPHI = auto()  # varphi' [rad/s]


class Energy(Layout):
    """The columns of :func:`energy_batch`'s output [J]."""

    KINETIC = auto()
    GRAVITY = auto()  # gravitational potential
    ELASTIC = auto()  # spring + end stop + ground


N_PARAMS = len(Par)
N_ACC = len(Acc)
#: parameter name (lower case) -> column, and the same for the accumulators
PAR = {m.name.lower(): int(m) for m in Par}
ACC = {m.name.lower(): int(m) for m in Acc}

SPRING_CODES = {
    "vrd": laws.SPRING_VRD,
    "vrd-eq27": laws.SPRING_VRD_EQ27,
    "linear": laws.SPRING_LINEAR,
    "preloaded": laws.SPRING_PRELOADED,
    "preloaded-zero-stiffness": laws.SPRING_PRELOADED,  # Eq 26 with k = 0
}

_LEGACY: dict[str, Any] = {
    **legacy_names("P_", Par), **legacy_names("A_", Acc),
    # the laws' former private names here (now public in .laws, same signatures)
    "_atan": laws.atan, "_cos_sin": laws.cos_sin, "_cos_sin_scalar": laws.cos_sin_any,
    "_spring_law": laws.spring_select, "_T3P8": laws._T3P8, "_TWO_OVER_PI": laws.TWO_OVER_PI,
    "SINCOS_MAX_ARG": laws.SINCOS_MAX_ARG,
}


def __getattr__(name: str) -> Any:
    """The names this module no longer defines (``A_T`` is now ``Acc.T``, ``_atan`` is
    ``laws.atan``), for code not yet moved to the new ones."""
    try:
        return _LEGACY[name]
    except KeyError:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}") from None


# --------------------------------------------------------------------- the spring law --
@nb.njit(**INLINE)
def _drum_table(p, tables):
    """(the tables flattened, the first index of lander row ``p``'s drum, nodes per table)."""
    n = tables.shape[2]
    return tables.ravel(), int(p[Par.TABLE]) * 2 * n, n


@nb.njit(**INLINE)
def spring_torque_only(phi, p, tables):
    """Restoring torque M_k(varphi) of the spring model (positive opposes compression)."""
    flat, base, n = _drum_table(p, tables)
    m0 = p[Par.M0]
    drum = laws.drum_excess(phi * (1.0 / p[Par.TABLE_DPHI]), flat, base, n, m0,
                            flat[base + n - 1] - m0)
    return laws.spring_select(p[Par.SPRING], phi, p[Par.K] * phi,
                              laws.preload_torque(phi, laws.preload_amplitude(m0), p[Par.F]),
                              drum)


@_cached
def spring_torque(phi, p, tables):
    """Restoring torque M_k(varphi) of the spring model and its potential V_k(varphi)."""
    code = p[Par.SPRING]
    k = p[Par.K]
    m0 = p[Par.M0]
    amplitude = laws.preload_amplitude(m0)
    drum = 0.0
    drum_potential = 0.0
    if code == laws.SPRING_VRD and phi > 0.0:  # (only the drum reads its table)
        flat, base, n = _drum_table(p, tables)
        h = p[Par.TABLE_DPHI]
        x = phi * (1.0 / h)
        drum = laws.drum_excess(x, flat, base, n, m0, flat[base + n - 1] - m0)
        drum_potential = laws.drum_excess_integral(phi, x, h, flat, base, n, m0)
    torque = laws.spring_select(code, phi, k * phi,
                                laws.preload_torque(phi, amplitude, p[Par.F]), drum)
    potential = laws.spring_select(code, phi, 0.5 * k * phi * phi,
                                   laws.preload_potential(phi, amplitude, p[Par.F]),
                                   drum_potential)
    return torque, potential


# ---------------------------------------------------------------------------- forces --
#: The generalised forces of the one-third lander at one state (see :func:`generalised_forces`).
Forces = namedtuple("Forces", [
    "m11", "m12", "m22",  # mass matrix [kg, kg m, kg m^2]
    "qy", "qphi",  # generalised forces without damping [N, N m]
    "c11", "c12", "c22",  # damping matrix C (generalised force -C q')
    "fk", "cg",  # the ground's elastic force [N] and its damping in force [N s/m]
    "ks", "cs",  # the end stop's elastic torque [N m] and its damping in force [N m s/rad]
    "yp",  # foot height [m]
    "over",  # deflection beyond the full stroke [rad]
    "jy",  # y_P' = y' + jy varphi' [m]
])


@nb.njit(**INLINE)
def generalised_forces(y, vy, phi, vphi, cth, sth, c_hinge, mk, mla, mlga, mtg, s, mt, m22, kgd,
                       cgd, phi_end, kend, cend):
    """Mass matrix, the generalised forces without damping and the damping matrix (:data:`Forces`).

    Scalars only (no arrays) and no branches (selects only), so that the block loop that
    inlines it carries no reference counting and vectorises. ``mk`` is the spring torque at
    ``phi``; ``mla = m_l a``, ``mlga = m_l g a``, ``mtg = M_t g``, ``m22 = J``. Damping is
    returned as a matrix C (generalised force -C q') so that the step can treat it implicitly:
    a large hinge damping on the light leg would otherwise limit the step.
    """
    yp = y + s * sth  # foot height
    jy = s * cth  # y_P' = y' + jy varphi'
    fk, cg = laws.ground_contact(yp, vy + jy * vphi, kgd, cgd)
    over = phi - phi_end
    ks, cs = laws.end_stop(over, vphi, kend, cend)
    c11, c12, c22 = laws.damping_matrix(c_hinge, cs, cg, jy)
    return Forces(
        m11=mt, m12=mla * cth, m22=m22,
        qy=-mtg + fk + mla * sth * vphi * vphi,
        qphi=-mlga * cth - mk - ks + jy * fk,
        c11=c11, c12=c12, c22=c22, fk=fk, cg=cg, ks=ks, cs=cs, yp=yp, over=over, jy=jy,
    )


@nb.njit(**INLINE)
def _forces_trig(y, vy, phi, vphi, cth, sth, c_hinge, p, tables):
    ml = p[Par.ML]
    a = p[Par.A]
    mt = p[Par.MC] + ml
    return generalised_forces(
        y, vy, phi, vphi, cth, sth, c_hinge, spring_torque_only(phi, p, tables), ml * a,
        ml * p[Par.G] * a, mt * p[Par.G], p[Par.S], mt, ml * a * a + p[Par.JQ], p[Par.KGD],
        p[Par.CGD], p[Par.PHI_END], p[Par.KEND], p[Par.CEND],
    )


@_cached
def forces(y, vy, phi, vphi, c_hinge, p, tables):
    """(:data:`Forces` at the state, cos theta, sin theta) of the lander with parameter row ``p``
    and hinge damping ``c_hinge`` [N m s/rad] (libm's cos and sin: for references)."""
    th = p[Par.TH0] + phi
    cth = math.cos(th)
    sth = math.sin(th)
    return _forces_trig(y, vy, phi, vphi, cth, sth, c_hinge, p, tables), cth, sth


#: Instantaneous accelerations of the continuous model (see :func:`accelerations_batch`).
Accelerations = namedtuple("Accelerations", ["ay", "aphi", "fn"])  # [m/s^2, rad/s^2, N]


@nb.njit(**JIT)
def _accelerations(y, vy, phi, vphi, c_hinge, p, tables):
    """Instantaneous accelerations and ground normal force of the continuous model (no friction)."""
    th = p[Par.TH0] + phi
    fr = _forces_trig(y, vy, phi, vphi, math.cos(th), math.sin(th), c_hinge, p, tables)
    qy = fr.qy - (fr.c11 * vy + fr.c12 * vphi)
    qphi = fr.qphi - (fr.c12 * vy + fr.c22 * vphi)
    det = fr.m11 * fr.m22 - fr.m12 * fr.m12
    return Accelerations(
        ay=(fr.m22 * qy - fr.m12 * qphi) / det,
        aphi=(fr.m11 * qphi - fr.m12 * qy) / det,
        fn=laws.ground_normal_force(fr.fk, fr.cg, vy + fr.jy * vphi),
    )


# ------------------------------------------------------------------ the SIMD block loop --
#: Landers integrated together by one call of :func:`run_block`. The scratch rows below hold
#: one block in structure-of-arrays form, and the lander loop inside each substep is written
#: without branches, so the compiler turns it into SIMD code (4 landers per instruction with
#: AVX2). With a compile-time block width the rows sit a known distance apart, which is what
#: lets the compiler prove the loop free of dependences between landers.
BLOCK = 32


class _Row(Layout):
    """The rows of the scratch block (one column per lander). Rows named as an :class:`Acc`
    column carry that accumulator through the call."""

    # running quantities (read and written every substep)
    Y = auto()
    VY = auto()
    PHI = auto()
    VPHI = auto()
    COS_TH = auto()
    SIN_TH = auto()
    T = auto()
    PEAK_DEC = auto()
    PEAK_DEC_STROKE = auto()
    PEAK_FN = auto()
    INVERTED = auto()
    ED = auto()
    W_HINGE = auto()
    W_GROUND = auto()
    W_FRICTION = auto()
    W_STOP = auto()
    W_RATCHET = auto()
    PHI_MAX = auto()
    Y_MAX_POST = auto()
    Y_MIN = auto()
    LIFTOFF = auto()
    ACC = auto()
    FN = auto()
    T_INV = auto()
    Y_INV = auto()
    BOTTOMED = auto()
    T_BOTTOM = auto()
    CRASHED = auto()
    DRUM = auto()  # the drum's torque above its preload at this substep's varphi
    BIG_TURN = auto()  # 1 where (cos, sin) need libm: a turn too large for the series
    # per-lander constants (read only)
    S = auto()
    KGD = auto()
    KEND = auto()
    MU = auto()
    VTOL = auto()
    PHI_END = auto()
    TH0 = auto()
    MLA = auto()  # m_l a
    MLGA = auto()  # m_l g a
    MTG = auto()  # M_t g
    MT = auto()  # M_t
    M22 = auto()  # J
    CGD = auto()
    CEND = auto()
    CODE = auto()  # spring model code
    PRE = auto()  # (2/pi) M_0
    K = auto()
    F = auto()
    ROW0 = auto()  # first index of the lander's drum table in the flat tables
    INV_H = auto()  # 1 / the table's node spacing [1/rad]
    END_EXCESS = auto()  # the drum's torque above M_0 at the end of the stroke
    M0 = auto()
    C_HINGE = auto()
    RATCHET = auto()
    INV_MT = auto()  # 1 / M_t
    MK = auto()  # the spring torque M_k at this substep's varphi
    # the hand-off between the two halves of a substep (_MidStep)
    VY1 = auto()
    VPHI1 = auto()
    FT = auto()
    CG = auto()
    FK = auto()
    KS = auto()
    CS = auto()


_N_ROWS = len(_Row)


# The accumulators a call carries: read into the block, and written back with the two it computes
# itself (cos and sin of the leg angle); written out by name, because a loop over a table of
# column pairs costs each call ~50 ns. A test checks that these name every accumulator.
@nb.njit(**INLINE)
def _load_accumulators(sc, j, acc, i):
    sc[_Row.T, j] = acc[i, Acc.T]
    sc[_Row.PEAK_DEC, j] = acc[i, Acc.PEAK_DEC]
    sc[_Row.PEAK_DEC_STROKE, j] = acc[i, Acc.PEAK_DEC_STROKE]
    sc[_Row.PEAK_FN, j] = acc[i, Acc.PEAK_FN]
    sc[_Row.INVERTED, j] = acc[i, Acc.INVERTED]
    sc[_Row.ED, j] = acc[i, Acc.ED]
    sc[_Row.W_HINGE, j] = acc[i, Acc.W_HINGE]
    sc[_Row.W_GROUND, j] = acc[i, Acc.W_GROUND]
    sc[_Row.W_FRICTION, j] = acc[i, Acc.W_FRICTION]
    sc[_Row.W_STOP, j] = acc[i, Acc.W_STOP]
    sc[_Row.W_RATCHET, j] = acc[i, Acc.W_RATCHET]
    sc[_Row.PHI_MAX, j] = acc[i, Acc.PHI_MAX]
    sc[_Row.Y_MAX_POST, j] = acc[i, Acc.Y_MAX_POST]
    sc[_Row.Y_MIN, j] = acc[i, Acc.Y_MIN]
    sc[_Row.LIFTOFF, j] = acc[i, Acc.LIFTOFF]
    sc[_Row.ACC, j] = acc[i, Acc.ACC]
    sc[_Row.FN, j] = acc[i, Acc.FN]
    sc[_Row.T_INV, j] = acc[i, Acc.T_INV]
    sc[_Row.Y_INV, j] = acc[i, Acc.Y_INV]
    sc[_Row.BOTTOMED, j] = acc[i, Acc.BOTTOMED]
    sc[_Row.T_BOTTOM, j] = acc[i, Acc.T_BOTTOM]
    sc[_Row.CRASHED, j] = acc[i, Acc.CRASHED]


@nb.njit(**INLINE)
def _store_accumulators(acc, i, sc, j):
    acc[i, Acc.T] = sc[_Row.T, j]
    acc[i, Acc.PEAK_DEC] = sc[_Row.PEAK_DEC, j]
    acc[i, Acc.PEAK_DEC_STROKE] = sc[_Row.PEAK_DEC_STROKE, j]
    acc[i, Acc.PEAK_FN] = sc[_Row.PEAK_FN, j]
    acc[i, Acc.INVERTED] = sc[_Row.INVERTED, j]
    acc[i, Acc.ED] = sc[_Row.ED, j]
    acc[i, Acc.W_HINGE] = sc[_Row.W_HINGE, j]
    acc[i, Acc.W_GROUND] = sc[_Row.W_GROUND, j]
    acc[i, Acc.W_FRICTION] = sc[_Row.W_FRICTION, j]
    acc[i, Acc.W_STOP] = sc[_Row.W_STOP, j]
    acc[i, Acc.W_RATCHET] = sc[_Row.W_RATCHET, j]
    acc[i, Acc.PHI_MAX] = sc[_Row.PHI_MAX, j]
    acc[i, Acc.Y_MAX_POST] = sc[_Row.Y_MAX_POST, j]
    acc[i, Acc.Y_MIN] = sc[_Row.Y_MIN, j]
    acc[i, Acc.LIFTOFF] = sc[_Row.LIFTOFF, j]
    acc[i, Acc.ACC] = sc[_Row.ACC, j]
    acc[i, Acc.FN] = sc[_Row.FN, j]
    acc[i, Acc.T_INV] = sc[_Row.T_INV, j]
    acc[i, Acc.Y_INV] = sc[_Row.Y_INV, j]
    acc[i, Acc.BOTTOMED] = sc[_Row.BOTTOMED, j]
    acc[i, Acc.T_BOTTOM] = sc[_Row.T_BOTTOM, j]
    acc[i, Acc.CRASHED] = sc[_Row.CRASHED, j]
    acc[i, Acc.COS_TH] = sc[_Row.COS_TH, j]
    acc[i, Acc.SIN_TH] = sc[_Row.SIN_TH, j]


#: What the first half of a substep hands to the second: the velocities after the implicit
#: solve and friction, the ground's normal and friction forces, the contact terms.
_MidStep = namedtuple("_MidStep", ["vy1", "vphi1", "fn", "ft", "cg", "fk", "ks", "cs"])


@nb.njit(**INLINE)
def _store_mid_step(sc, j, mid):
    sc[_Row.VY1, j] = mid.vy1
    sc[_Row.VPHI1, j] = mid.vphi1
    sc[_Row.FN, j] = mid.fn
    sc[_Row.FT, j] = mid.ft
    sc[_Row.CG, j] = mid.cg
    sc[_Row.FK, j] = mid.fk
    sc[_Row.KS, j] = mid.ks
    sc[_Row.CS, j] = mid.cs


@nb.njit(**INLINE)
def _load_mid_step(sc, j):
    return _MidStep(vy1=sc[_Row.VY1, j], vphi1=sc[_Row.VPHI1, j], fn=sc[_Row.FN, j],
                    ft=sc[_Row.FT, j], cg=sc[_Row.CG, j], fk=sc[_Row.FK, j], ks=sc[_Row.KS, j],
                    cs=sc[_Row.CS, j])


@nb.njit(**INLINE)
def _track_state(sc, j, y, phi, t, yp, inverted):
    """The metrics of lander ``j``'s current state (``y``, ``phi`` at time ``t``, foot height
    ``yp``): extremes, flags, the first bottom-out.

    Each update is idempotent, so doing it at the start of every substep, and once more after
    the last, counts every state once. Selects only (the substep loop inlines it)."""
    sc[_Row.Y_MAX_POST, j] = (y if inverted and y > sc[_Row.Y_MAX_POST, j]
                              else sc[_Row.Y_MAX_POST, j])
    sc[_Row.LIFTOFF, j] = 1.0 if inverted and yp > 0.0 else sc[_Row.LIFTOFF, j]
    sc[_Row.PHI_MAX, j] = phi if phi > sc[_Row.PHI_MAX, j] else sc[_Row.PHI_MAX, j]
    first_bottom = phi > sc[_Row.PHI_END, j] and sc[_Row.BOTTOMED, j] == 0.0
    sc[_Row.T_BOTTOM, j] = t if first_bottom else sc[_Row.T_BOTTOM, j]
    sc[_Row.BOTTOMED, j] = 1.0 if first_bottom else sc[_Row.BOTTOMED, j]
    sc[_Row.Y_MIN, j] = y if y < sc[_Row.Y_MIN, j] else sc[_Row.Y_MIN, j]
    sc[_Row.CRASHED, j] = 1.0 if y <= 0.0 else sc[_Row.CRASHED, j]


@_cached
def run_block(lo, hi, state, acc, params, tables, damping, ratchet, active, n_substeps, dt):
    """Advance landers ``lo`` to ``hi - 1`` (at most BLOCK of them) by ``n_substeps`` steps.

    ``damping`` [N m s/rad], ``ratchet`` and ``active`` (0/1 numbers) are indexed by lander like
    ``state`` (an empty ``active`` means every lander).
    Landers that are not ``active``, or that have gone non-finite, are computed with the others
    but left as they were. Each lander's arithmetic is the same whatever the block holds, and
    the compiled SIMD and scalar forms of the loop perform the same IEEE operations, so one
    lander gives bit for bit the same numbers alone or in any batch.
    """
    m = hi - lo
    if m < 0 or m > BLOCK:
        raise ValueError("run_block: hi - lo must lie in [0, BLOCK]")
    R = _Row
    sc = np.empty((_N_ROWS, BLOCK))
    n_table = tables.shape[2]
    flat = tables.ravel()
    for j in range(m):
        i = lo + j
        sc[R.Y, j] = state[i, State.Y]
        sc[R.VY, j] = state[i, State.VY]
        sc[R.PHI, j] = state[i, State.PHI]
        sc[R.VPHI, j] = state[i, State.VPHI]
        _load_accumulators(sc, j, acc, i)
        ml = params[i, Par.ML]
        a = params[i, Par.A]
        mt = params[i, Par.MC] + ml
        g = params[i, Par.G]
        table = int(params[i, Par.TABLE])
        sc[R.S, j] = params[i, Par.S]
        sc[R.KGD, j] = params[i, Par.KGD]
        sc[R.KEND, j] = params[i, Par.KEND]
        sc[R.MU, j] = params[i, Par.MU]
        sc[R.VTOL, j] = params[i, Par.VTOL]
        sc[R.PHI_END, j] = params[i, Par.PHI_END]
        sc[R.TH0, j] = params[i, Par.TH0]
        sc[R.MLA, j] = ml * a
        sc[R.MLGA, j] = ml * g * a
        sc[R.MTG, j] = mt * g
        sc[R.MT, j] = mt
        sc[R.INV_MT, j] = 1.0 / mt
        sc[R.M22, j] = ml * a * a + params[i, Par.JQ]
        sc[R.CGD, j] = params[i, Par.CGD]
        sc[R.CEND, j] = params[i, Par.CEND]
        sc[R.CODE, j] = params[i, Par.SPRING]
        sc[R.PRE, j] = laws.preload_amplitude(params[i, Par.M0])
        sc[R.K, j] = params[i, Par.K]
        sc[R.F, j] = params[i, Par.F]
        sc[R.ROW0, j] = table * 2 * n_table
        sc[R.INV_H, j] = 1.0 / params[i, Par.TABLE_DPHI]
        sc[R.END_EXCESS, j] = tables[table, 0, n_table - 1] - params[i, Par.M0]
        sc[R.M0, j] = params[i, Par.M0]
        sc[R.C_HINGE, j] = damping[i]
        sc[R.RATCHET, j] = 1.0 if ratchet[i] != 0 else 0.0
    # (cos, sin) of each leg angle theta_0 + varphi, in SIMD; libm's where the angle is huge
    for j in range(m):
        th = sc[R.TH0, j] + sc[R.PHI, j]
        cth, sth = laws.cos_sin(th)
        sc[R.COS_TH, j] = cth
        sc[R.SIN_TH, j] = sth
        sc[R.BIG_TURN, j] = 0.0 if abs(th) <= laws.SINCOS_MAX_ARG else 1.0  # (NaN included)
    inv_dt = 1.0 / dt
    for _ in range(n_substeps):
        # (cos, sin) from libm where the last step's flag asks for it; then the drum table lookup
        # (a gather, kept out of the SIMD loops)
        for j in range(m):
            if sc[R.BIG_TURN, j] != 0.0:
                cth, sth = laws.cos_sin_any(sc[R.TH0, j] + sc[R.PHI, j])
                sc[R.COS_TH, j] = cth
                sc[R.SIN_TH, j] = sth
            sc[R.DRUM, j] = laws.drum_excess(sc[R.PHI, j] * sc[R.INV_H, j], flat,
                                             int(sc[R.ROW0, j]), n_table, sc[R.M0, j],
                                             sc[R.END_EXCESS, j])
        for j in range(m):
            phi = sc[R.PHI, j]
            # spring torque M_k(varphi), as spring_torque_only
            sc[R.MK, j] = laws.spring_select(sc[R.CODE, j], phi, sc[R.K, j] * phi,
                                             laws.preload_torque(phi, sc[R.PRE, j], sc[R.F, j]),
                                             sc[R.DRUM, j])
        for j in range(m):
            y = sc[R.Y, j]
            vy = sc[R.VY, j]
            phi = sc[R.PHI, j]
            vphi = sc[R.VPHI, j]
            cth = sc[R.COS_TH, j]
            sth = sc[R.SIN_TH, j]
            s = sc[R.S, j]
            fr = generalised_forces(
                y, vy, phi, vphi, cth, sth, sc[R.C_HINGE, j], sc[R.MK, j], sc[R.MLA, j],
                sc[R.MLGA, j], sc[R.MTG, j], s, sc[R.MT, j], sc[R.M22, j], sc[R.KGD, j],
                sc[R.CGD, j], sc[R.PHI_END, j], sc[R.KEND, j], sc[R.CEND, j],
            )
            # the metrics of the state the previous substep reached
            _track_state(sc, j, y, phi, sc[R.T, j], fr.yp, sc[R.INVERTED, j] != 0.0)
            # (M + dt C) v1 = M v + dt Q: damping implicit, everything else explicit
            a11 = fr.m11 + dt * fr.c11
            a12 = fr.m12 + dt * fr.c12
            a22 = fr.m22 + dt * fr.c22
            inv_det_a = 1.0 / (a11 * a22 - a12 * a12)
            r1 = fr.m11 * vy + fr.m12 * vphi + dt * fr.qy
            r2 = fr.m12 * vy + fr.m22 * vphi + dt * fr.qphi
            vy1 = (a22 * r1 - a12 * r2) * inv_det_a
            vphi1 = (a11 * r2 - a12 * r1) * inv_det_a
            fn = laws.ground_normal_force(fr.fk, fr.cg, vy1 + fr.jy * vphi1)  # what it applies

            # Coulomb friction at the foot, implicit (laws.coulomb_friction), with the
            # velocity change it causes along x_P' = jx varphi'
            mu_n = sc[R.MU, j] * fn
            jx = -s * sth
            w = jx * jx * a11 * inv_det_a  # inverse effective mass of the foot along x
            ft = laws.coulomb_friction(mu_n, jx * vphi1, sc[R.VTOL, j], dt * w)
            friction = mu_n > 0.0
            vy1 = vy1 + dt * (-a12 * inv_det_a) * jx * ft if friction else vy1
            vphi1 = vphi1 + dt * (a11 * inv_det_a) * jx * ft if friction else vphi1
            fn = laws.ground_normal_force(fr.fk, fr.cg, vy1 + fr.jy * vphi1) if friction else fn

            _store_mid_step(sc, j, _MidStep(vy1=vy1, vphi1=vphi1, fn=fn, ft=ft, cg=fr.cg,
                                            fk=fr.fk, ks=fr.ks, cs=fr.cs))
        # the second half of the step, split off because a lander's substep is one long chain
        # of dependent operations: shorter loops let the processor overlap more landers' chains
        for j in range(m):
            y = sc[R.Y, j]
            vy = sc[R.VY, j]
            phi = sc[R.PHI, j]
            vphi = sc[R.VPHI, j]
            cth = sc[R.COS_TH, j]
            sth = sc[R.SIN_TH, j]
            t = sc[R.T, j]
            s = sc[R.S, j]
            inverted = sc[R.INVERTED, j] != 0.0
            mid = _load_mid_step(sc, j)
            vy1 = mid.vy1
            vphi1 = mid.vphi1
            fn = mid.fn
            c_hinge = sc[R.C_HINGE, j]
            kgd = sc[R.KGD, j]
            kend = sc[R.KEND, j]
            mt = sc[R.MT, j]
            m22 = sc[R.M22, j]
            m12 = sc[R.MLA, j] * cth
            jy = s * cth
            jx = -s * sth
            yp = y + s * sth
            over = phi - sc[R.PHI_END, j]
            vphi_damped = vphi1
            vyp_damped = vy1 + jy * vphi1  # the foot's vertical velocity the ground damper saw
            # The ratchet: while engaged the leg may compress but never turn back (varphi' >= 0).
            # A constraint impulse on varphi alone (a torque between leg and chassis) removes the
            # backward motion: M dv = (0, lam), lam = -varphi' det(M) / M_11.
            held = sc[R.RATCHET, j] != 0.0 and vphi1 < 0.0
            inv_mt = sc[R.INV_MT, j]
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
            sc[R.W_HINGE, j] += c_hinge * vphi_damped * vphi_mid * dt
            w_stop = (mid.cs * vphi_damped * vphi_mid * dt if mid.ks > 0.0
                      else -kend * over * vphi_mid * dt)
            sc[R.W_STOP, j] += w_stop if over > 0.0 else 0.0
            vyp_mid = vy_mid + jy * vphi_mid
            w_ground = (mid.cg * vyp_damped * vyp_mid * dt if mid.fk > 0.0
                        else -kgd * yp * vyp_mid * dt)
            sc[R.W_GROUND, j] += w_ground if yp < 0.0 else 0.0
            sc[R.W_FRICTION, j] += -mid.ft * jx * vphi_mid * dt if mid.ft != 0.0 else 0.0
            sc[R.W_RATCHET, j] += -lam * vphi_mid

            # metrics of this step
            a_meas = (vy1 - vy) * inv_dt
            sc[R.ACC, j] = a_meas
            sc[R.PEAK_DEC, j] = a_meas if a_meas > sc[R.PEAK_DEC, j] else sc[R.PEAK_DEC, j]
            sc[R.PEAK_FN, j] = fn if fn > sc[R.PEAK_FN, j] else sc[R.PEAK_FN, j]
            sc[R.PEAK_DEC_STROKE, j] = (a_meas if not inverted and a_meas > sc[R.PEAK_DEC_STROKE, j]
                                        else sc[R.PEAK_DEC_STROKE, j])
            moving_down = vy1 < 0.0
            # E_d of Eq 28 is F_y dy_G while the chassis moves down. At the inversion positions
            # are piecewise linear in time, so the lowest point is y itself, reached at t, and
            # the half step down before it still counts toward E_d: both are continuous in the
            # parameters (the Table 4 fit needs that).
            e_d = -fn * vy_mid * dt if moving_down else -fn * 0.5 * vy * dt
            sc[R.ED, j] += 0.0 if inverted else e_d
            inverts = not inverted and not moving_down
            sc[R.T_INV, j] = t if inverts else sc[R.T_INV, j]
            sc[R.Y_INV, j] = y if inverts else sc[R.Y_INV, j]
            sc[R.Y_MAX_POST, j] = y if inverts else sc[R.Y_MAX_POST, j]
            sc[R.INVERTED, j] = 1.0 if inverted or inverts else 0.0

            # drift, and (cos, sin) of the leg angle rotated by d instead of recomputed
            d = dt * vphi1
            sc[R.Y, j] = y + dt * vy1
            sc[R.PHI, j] = phi + d
            sc[R.VY, j] = vy1
            sc[R.VPHI, j] = vphi1
            sc[R.T, j] = t + dt
            d2 = d * d
            cd = 1.0 - d2 * (0.5 - d2 * (1.0 / 24.0 - d2 * (1.0 / 720.0)))
            sd = d * (1.0 - d2 * (1.0 / 6.0 - d2 * (1.0 / 120.0 - d2 * (1.0 / 5040.0))))
            sc[R.COS_TH, j] = cth * cd - sth * sd
            sc[R.SIN_TH, j] = sth * cd + cth * sd
            sc[R.BIG_TURN, j] = 0.0 if -0.02 < d < 0.02 else 1.0  # the series' error > 1e-16
    for j in range(m):
        if sc[R.BIG_TURN, j] != 0.0:
            cth, sth = laws.cos_sin_any(sc[R.TH0, j] + sc[R.PHI, j])
            sc[R.COS_TH, j] = cth
            sc[R.SIN_TH, j] = sth
    for j in range(m):
        i = lo + j
        if (active.size and active[i] == 0) or acc[i, Acc.NONFINITE] != 0.0:
            continue
        y = sc[R.Y, j]
        vy = sc[R.VY, j]
        phi = sc[R.PHI, j]
        vphi = sc[R.VPHI, j]
        # the metrics of the state the last substep reached
        _track_state(sc, j, y, phi, sc[R.T, j], y + sc[R.S, j] * sc[R.SIN_TH, j],
                     sc[R.INVERTED, j] != 0.0)
        state[i, State.Y] = y
        state[i, State.VY] = vy
        state[i, State.PHI] = phi
        state[i, State.VPHI] = vphi
        _store_accumulators(acc, i, sc, j)
        acc[i, Acc.PEAK_SF] = sc[R.PEAK_DEC, j] + params[i, Par.G]
        if not (math.isfinite(y) and math.isfinite(vy) and math.isfinite(phi)
                and math.isfinite(vphi)):
            acc[i, Acc.NONFINITE] = 1.0  # frozen from now on; the caller raises


class Ctrl(Layout):
    """The per-lander control row :func:`step_blocks` reads (0/1 numbers for the flags)."""

    DAMPING = auto()  # hinge damping [N m s/rad]
    RATCHET = auto()  # 1: the ratchet is engaged
    ACTIVE = auto()  # 1: the lander takes the step


@_cached
def step_blocks(state, acc, params, tables, ctrl, n_substeps, dt, b_lo, b_hi):
    """Blocks ``b_lo`` to ``b_hi - 1`` of the batch (landers ``BLOCK * b_lo`` onwards) by
    ``n_substeps`` steps of ``dt``, with the hinge damping, ratchet and activity of ``ctrl``
    (N, len(Ctrl)). Blocks are independent: any split over threads gives the same numbers."""
    n = state.shape[0]
    for b in range(b_lo, b_hi):
        lo = b * BLOCK
        run_block(lo, min(lo + BLOCK, n), state, acc, params, tables, ctrl[:, Ctrl.DAMPING],
                  ctrl[:, Ctrl.RATCHET], ctrl[:, Ctrl.ACTIVE], n_substeps, dt)


#: Batches of more than this many landers use several threads (identical results).
PARALLEL_THRESHOLD = 2 * BLOCK


def n_blocks(n: int) -> int:
    """Blocks of a batch of ``n`` landers."""
    return (n + BLOCK - 1) // BLOCK


def step_batch(
    state: np.ndarray,
    acc: np.ndarray,
    params: np.ndarray,
    tables: np.ndarray,
    damping: np.ndarray,
    ratchet: np.ndarray,
    n_substeps: int,
    dt: float,
    stepper: threads.Stepper | None = None,
) -> None:
    """Advance every lander by ``n_substeps`` steps of ``dt`` seconds, in place.

    ``state`` (N, 4) float64 (:class:`State`), ``acc`` (N, N_ACC) float64 (:class:`Acc`),
    ``params`` (N, N_PARAMS) float64 (:class:`Par`), ``tables`` (D, 2, G) float64, ``damping``
    (N,) hinge damping in N m s/rad, ``ratchet`` (N,) bool. A lander whose state goes
    non-finite is frozen and flagged in ``acc[:, Acc.NONFINITE]``; the caller turns that into
    an error. Batches above PARALLEL_THRESHOLD run on ``stepper``'s threads (a fresh one's
    by default; :class:`vrd_gym.physics.threads.Stepper`).
    """
    ctrl = np.empty((state.shape[0], len(Ctrl)))
    ctrl[:, Ctrl.DAMPING] = damping
    ctrl[:, Ctrl.RATCHET] = ratchet
    ctrl[:, Ctrl.ACTIVE] = 1.0
    step_ctrl(state, acc, params, tables, ctrl, n_substeps, dt, stepper)


def step_ctrl(
    state: np.ndarray,
    acc: np.ndarray,
    params: np.ndarray,
    tables: np.ndarray,
    ctrl: np.ndarray,
    n_substeps: int,
    dt: float,
    stepper: threads.Stepper | None = None,
) -> None:
    """:func:`step_batch` with the hinge damping, ratchet and activity of each lander in the
    row ``ctrl`` (N, len(Ctrl)) float64 (a caller that steps often keeps one)."""
    n = state.shape[0]
    args = (state, acc, params, tables, ctrl, int(n_substeps), float(dt))
    if n <= PARALLEL_THRESHOLD:
        step_blocks(*args, 0, n_blocks(n))
    else:
        (stepper or threads.Stepper()).run(step_blocks, args, n_blocks(n))


_EVERY = np.zeros(0, dtype=np.bool_)  # the ``active`` of run_block that means every lander


# -------------------------------------------------------------------------- energies --
@nb.njit(**JIT)
def _energy_one(st, p, tables, c_hinge, dt):
    """(kinetic, gravitational, elastic) energy of one lander [J] (see :func:`energy_batch`)."""
    ml = p[Par.ML]
    a = p[Par.A]
    g = p[Par.G]
    y, vy, phi, vphi = st[State.Y], st[State.VY], st[State.PHI], st[State.VPHI]
    # The stored velocity is the leapfrog half-step one; energy is evaluated with the velocity
    # synchronised to the positions, v + dt/2 * a(q, v), which makes it second-order accurate.
    r = _accelerations(y, vy, phi, vphi, c_hinge, p, tables)
    vy = vy + 0.5 * dt * r.ay
    vphi = vphi + 0.5 * dt * r.aphi
    th = p[Par.TH0] + phi
    cth = math.cos(th)
    sth = math.sin(th)
    mt = p[Par.MC] + ml
    kinetic = laws.kinetic_energy(mt, ml * a, ml * a * a + p[Par.JQ], cth, vy, vphi)
    potential = laws.gravity_potential(mt * g, ml * g * a, y, sth)
    vk = spring_torque(phi, p, tables)[1]
    vstop = laws.end_stop_potential(phi - p[Par.PHI_END], p[Par.KEND])
    vground = laws.ground_potential(y + p[Par.S] * sth, p[Par.KGD])
    return kinetic, potential, vk + vstop + vground


@_cached
def energy_batch(state, params, tables, damping, dt, out):
    """Kinetic, gravitational and elastic (spring + end stop + ground) energy per lander [J]
    into ``out`` (N, 3) (columns :class:`Energy`).

    ``dt`` is the step the state was advanced with (0 for a state whose velocity is exact).
    """
    for i in range(state.shape[0]):
        kinetic, gravity, elastic = _energy_one(state[i], params[i], tables, damping[i], dt)
        out[i, Energy.KINETIC] = kinetic
        out[i, Energy.GRAVITY] = gravity
        out[i, Energy.ELASTIC] = elastic


@_cached
def start_leapfrog(state, params, tables, damping, dt):
    """Turn exact initial velocities into the half-step velocities the integrator stores."""
    for i in range(state.shape[0]):
        st = state[i]
        r = _accelerations(st[State.Y], st[State.VY], st[State.PHI], st[State.VPHI], damping[i],
                           params[i], tables)
        st[State.VY] -= 0.5 * dt * r.ay
        st[State.VPHI] -= 0.5 * dt * r.aphi


@_cached
def accelerations_batch(state, params, tables, damping, out):
    """Instantaneous (y'', varphi'', F_n) of each lander without friction (for references)."""
    for i in range(state.shape[0]):
        st = state[i]
        r = _accelerations(st[State.Y], st[State.VY], st[State.PHI], st[State.VPHI], damping[i],
                           params[i], tables)
        out[i, 0] = r.ay
        out[i, 1] = r.aphi
        out[i, 2] = r.fn
