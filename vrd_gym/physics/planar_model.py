"""From :class:`~vrd_gym.params_planar.PlanarLanderParams` to the planar kernel's arrays, and the
exact touchdown of the ballistic fall (docs/planar_model.md §8).

This is the only place that knows both the parameter object and the planar kernel's layouts.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq

from ..params_planar import PlanarLanderParams
from . import kernel as K
from . import planar_kernel as PK
from .model import TableSet, pack

__all__ = [
    "Touchdown",
    "controls_row",
    "initial_acc",
    "pack_planar",
    "touchdown",
]

#: Samples of the fall scanned for the first foot contact before it is refined by brentq.
FALL_SCAN_POINTS = 2048


def pack_planar(params: PlanarLanderParams, tables: TableSet) -> np.ndarray:
    """The planar kernel's parameter row (the leg's first-core row, then the planar fields),
    registering the leg's drum in ``tables`` when it has one."""
    row = np.zeros(PK.N_PARAMS)
    row[: K.N_PARAMS] = pack(params.leg, tables)
    row[PK.PAR.CHASSIS_MASS] = params.chassis_mass_kg
    row[PK.PAR.COM_HEIGHT] = params.chassis_com_height_m
    row[PK.PAR.PITCH_INERTIA] = params.chassis_pitch_inertia
    row[PK.PAR.HINGE_RADIUS] = params.hinge_radius_m
    row[PK.PAR.AXIAL_INERTIA] = params.leg_axial_inertia_kgm2
    row[PK.PAR.SLOPE_SIN] = math.sin(params.slope_rad)
    row[PK.PAR.SLOPE_COS] = math.cos(params.slope_rad)
    row[PK.PAR.UNLOADING_STIFFNESS] = params.soil_unloading_stiffness_N_per_m
    row[PK.PAR.CORNER_RADIUS] = params.chassis_radius_m
    row[PK.PAR.CORNER_BOTTOM] = params.chassis_bottom_m
    row[PK.PAR.CORNER_TOP] = params.chassis_top_m
    row[PK.PAR.SETTLE_SPEED] = params.settle_speed_m_s
    row[PK.PAR.SETTLE_RATE] = params.settle_pitch_rate_rad_s
    return row


def controls_row(damping1: float, damping23: float, ratchet1: bool, ratchet23: bool) -> np.ndarray:
    """One lander's control row: hinge damping of leg 1 and of legs 2-3, their ratchets."""
    row = np.zeros(PK.N_CONTROLS)
    row[PK.CONTROL.DAMPING1] = damping1
    row[PK.CONTROL.DAMPING23] = damping23
    row[PK.CONTROL.RATCHET1] = 1.0 if ratchet1 else 0.0
    row[PK.CONTROL.RATCHET23] = 1.0 if ratchet23 else 0.0
    return row


@dataclass(frozen=True)
class Touchdown:
    """The first foot contact of the ballistic fall and the state it hands to the kernel."""

    state: np.ndarray  # (N_STATE,): exact velocities (not yet the leapfrog's half step)
    time_from_release_s: float  # release: the instant the vertical velocity was zero
    # how much before the nominal touchdown the first contact came (< 0: after)
    before_nominal_s: float
    first_contact: str  # "leg1", "legs23" or "all" (within 1e-12 m of each other)


def _body_offsets(params: PlanarLanderParams) -> tuple[np.ndarray, float]:
    """The feet (leg 1, leg 2) in the body frame at rest, and the total CoM's height above O."""
    leg = params.leg
    th0 = leg.rest_angle_rad
    s = leg.leg_length_m
    rh = params.hinge_radius_m
    feet = np.array([[rh + s * math.cos(th0), s * math.sin(th0)],
                     [-0.5 * (rh + s * math.cos(th0)), s * math.sin(th0)]])
    a = leg.leg_com_distance_m
    h_g = (params.chassis_mass_kg * params.chassis_com_height_m
           + 3.0 * leg.leg_mass_kg * a * math.sin(th0)) / params.total_mass_kg
    return feet, h_g


def touchdown(params: PlanarLanderParams) -> Touchdown:
    """The state at the first foot contact of the ballistic fall (docs/planar_model.md §8).

    The lander falls as a rigid body, its legs resting on their stops: its centre of mass on a
    parabola, its pitch turning at the constant given rate. At the **nominal touchdown instant**
    its centre of mass is where a level lander's is when that one touches the ground (above the
    point x = 0 of the slope), with the given velocity (horizontal
    ``touchdown_horizontal_velocity_m_s``, vertical ``leg.touchdown_speed_m_s`` downwards), pitch
    and pitch rate; its fall started at rest vertically (release). A pitched or turning lander
    meets the ground before or after that instant: the fall is scanned from release and the
    first contact refined with scipy's brentq. A level lander without pitch rate over flat ground
    touches exactly at the nominal instant (the one-third model's touchdown). With a touchdown
    speed of zero there is no fall: the lander is set down on its lowest foot, at rest.
    Raises ValueError (naming the parameters) when no such fall exists.
    """
    leg = params.leg
    g = leg.gravity_m_s2
    sa, ca = math.sin(params.slope_rad), math.cos(params.slope_rad)
    feet, h_g = _body_offsets(params)
    psi_n = params.pitch_rad
    omega = params.pitch_rate_rad_s
    vx = params.touchdown_horizontal_velocity_m_s
    vy_n = -leg.touchdown_speed_m_s

    def rotate(psi: float, p: np.ndarray) -> np.ndarray:
        c, s = math.cos(psi), math.sin(psi)
        return np.array([p[0] * c - p[1] * s, p[0] * s + p[1] * c])

    com = np.array([0.0, h_g])  # the total CoM in the body frame, above O
    if vy_n == 0.0:  # no fall: set down on the lowest foot at the given pitch
        dist = [sa * rotate(psi_n, f)[0] + ca * rotate(psi_n, f)[1] for f in feet]
        o_n = np.array([0.0, -min(dist) / ca])
    else:  # the CoM where a level lander's is at its touchdown
        o_n = np.array([0.0, -min(sa * f[0] + ca * f[1] for f in feet) / ca])
        o_n = o_n + (com - rotate(psi_n, com))
    com_n = rotate(psi_n, com)

    def o_at(tau: float) -> tuple[np.ndarray, float]:
        """O and the pitch at tau: the CoM on its parabola, the body turning about it (written
        so that tau = 0 gives the nominal O to the bit)."""
        psi = psi_n + omega * tau
        fall = np.array([vx * tau, vy_n * tau - 0.5 * g * tau * tau])
        return o_n + fall + (com_n - rotate(psi, com)), psi

    def foot_distance(tau: float, k: int) -> float:
        o, psi = o_at(tau)
        pf = o + rotate(psi, feet[k])
        return sa * pf[0] + ca * pf[1]

    def lowest(tau: float) -> float:
        return min(foot_distance(tau, 0), foot_distance(tau, 1))

    def _lowest_on_fall(taus: np.ndarray) -> np.ndarray:
        """The lowest foot's distance at many instants (the scan, vectorised; the same
        arithmetic as foot_distance)."""
        psi = psi_n + omega * taus
        c, s = np.cos(psi), np.sin(psi)
        ox = o_n[0] + vx * taus + (com_n[0] - (com[0] * c - com[1] * s))
        oy = o_n[1] + (vy_n * taus - 0.5 * g * taus * taus) + (com_n[1] - (com[0] * s + com[1] * c))
        dist = [sa * (ox + f[0] * c - f[1] * s) + ca * (oy + f[0] * s + f[1] * c) for f in feet]
        return np.minimum(dist[0], dist[1])

    def where(tau: float) -> str:
        return (f"touchdown_pitch_deg = {params.touchdown_pitch_deg!r}, "
                f"touchdown_pitch_rate_deg_s = {params.touchdown_pitch_rate_deg_s!r}, "
                f"touchdown_horizontal_velocity_m_s = {vx!r}, slope_deg = {params.slope_deg!r}")

    tau_star = 0.0
    if vy_n == 0.0:
        if lowest(1e-9) > 1e-12:
            raise ValueError(
                f"with a touchdown speed of 0 the lowest foot leaves the ground ({where(0.0)}); "
                "valid: a normal approach speed >= 0")
    else:
        tau_r = vy_n / g  # release: the vertical velocity was zero
        if lowest(tau_r) <= 0.0:
            raise ValueError(
                f"no ballistic fall reaches the ground from above: at release ({-tau_r:.4g} s "
                f"before the nominal touchdown) a foot would lie inside the slope "
                f"({where(tau_r)}); "
                "valid: a smaller pitch, pitch rate or downhill velocity, or a larger touchdown "
                "speed")
        # the first contact lies between release and the instant the CoM has fallen well past
        # the level lander's touchdown height
        tau_end = max(0.05, 0.3 / -vy_n)
        taus = np.concatenate([np.linspace(tau_r, 0.0, FALL_SCAN_POINTS),
                               np.linspace(0.0, tau_end, FALL_SCAN_POINTS)[1:]])
        below = np.flatnonzero(_lowest_on_fall(taus) <= 0.0)
        hit = int(below[0]) if below.size else None
        if hit is None:
            raise ValueError(f"the lander never reaches the ground ({where(tau_end)}); valid: a "
                             "normal approach speed > 0")
        lo, hi = float(taus[hit - 1]), float(taus[hit])
        roots = []
        for f in range(2):
            if foot_distance(hi, f) <= 0.0 < foot_distance(lo, f):
                root = brentq(foot_distance, lo, hi, args=(f,), xtol=1e-15,
                              rtol=4 * np.finfo(float).eps)
                step = 4.0 * np.finfo(float).eps * max(abs(root), hi - lo)
                for _ in range(64):  # the contact, not a hair past it
                    if foot_distance(root, f) >= 0.0:
                        break
                    root = max(root - step, lo)
                    step *= 2.0
                roots.append(root)
        tau_star = min(roots)
    o, psi = o_at(tau_star)
    vo = np.array([vx, vy_n - g * tau_star]) + omega * h_g * np.array([math.cos(psi),
                                                                        math.sin(psi)])
    state = np.zeros(PK.N_STATE)
    state[PK.STATE.X] = o[0]
    state[PK.STATE.Y] = o[1]
    state[PK.STATE.PITCH] = psi
    state[PK.STATE.VX] = vo[0]
    state[PK.STATE.VY] = vo[1]
    state[PK.STATE.VPITCH] = omega
    d = [foot_distance(tau_star, f) for f in range(2)]
    first = "all" if abs(d[0] - d[1]) < 1e-12 else ("leg1" if d[0] < d[1] else "legs23")
    release = vy_n / g
    return Touchdown(state, tau_star - release, -tau_star, first)


def initial_acc(params: PlanarLanderParams, state: np.ndarray, tables: np.ndarray,
                row: np.ndarray) -> np.ndarray:
    """A fresh accumulator row for a lander starting at ``state`` (running extremes primed)."""
    acc = np.zeros(PK.N_ACC)
    for name in ("PEAK_DEC", "PEAK_DEC_STROKE", "PEAK_ACC_MAG", "PEAK_FN", "N_MAX_POST"):
        acc[PK.ACC[name]] = -np.inf
    for name in ("T_BOTTOM1", "T_BOTTOM23", "T_CRASH", "T_TIP"):
        acc[PK.ACC[name]] = -1.0
    acc[PK.ACC.T_INV] = np.nan
    acc[PK.ACC.N_INV] = np.nan
    acc[PK.ACC.N_MIN] = np.inf
    acc[PK.ACC.MARGIN_MIN] = np.inf
    obs = np.empty((1, PK.N_OBS))
    PK.geometry_batch(state[None, :], row[None, :], obs)
    acc[PK.ACC.MARGIN_LAST] = obs[0, PK.OBS.MARGIN]
    return acc
