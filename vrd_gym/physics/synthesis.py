"""Synthesis of the Variable Radius Drum (Sec 3.1, Eqs 5, 7-17 of the paper).

Interpretation (see ``docs/model.md``): the paper integrates Eq 11 "from alpha_0 = beta_0 = 0"
with the spring at ``F_1 = F_max`` (Eq 8), and Fig 6 calls alpha = 0 the *end* position with the
leg *open* (beta = 0). We therefore measure alpha and beta from the end of the stroke (full
compression) backwards. Eq 10's lever arm then reads ``s cos(u + phi - beta)``: the printed
``u + phi - Delta beta + beta`` is the same angle written with beta counted from touchdown. Only
this reading is physical: with both counted from touchdown, Eq 8 would make the spring force fall
while it absorbs energy. With it, Eqs 8, 9, 13 and 14 hold as printed, and the leg deflection used
by the dynamics is ``varphi = Delta beta - beta``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property, lru_cache

import numpy as np
from scipy.integrate import solve_ivp

from ..params import LanderParams

__all__ = [
    "MAX_SYNTHESIS_STEPS",
    "MIN_SYNTHESIS_STEPS",
    "SYNTHESIS_STEP_RAD",
    "TABLE_POINTS",
    "VRDDesign",
    "synthesize",
]

#: delta alpha of Eq 13 [rad].
SYNTHESIS_STEP_RAD = 6.28e-4
#: The drum's rotation over the stroke (Delta alpha, Eq 14) in synthesis steps: at least this
#: many (a profile of fewer nodes has no second difference, Eq 17) ...
MIN_SYNTHESIS_STEPS = 2
#: ... and at most this many (200 000 steps: 20 turns of the drum; the profile's arrays stay
#: below a few tens of MB).
MAX_SYNTHESIS_STEPS = 200_000

#: The parameters the drum depends on (named by a synthesis error).
_DRUM_FIELDS = ("spring_max_force_N", "spring_stiffness_N_per_m", "leg_pulley_radius_m",
                "spring_pulley_radius_m", "drum_centre_distance_m", "design_foot_force_N",
                "leg_length_m", "end_angle_deg", "u_deg", "stroke_m")
#: Nodes of the uniform leg-deflection table the dynamics interpolate the drum torque on.
TABLE_POINTS = 1025


@dataclass(frozen=True, eq=False)
class VRDDesign:
    """A synthesised drum: the map between drum angle and leg angle and everything derived.

    Angles ``alpha`` (drum) and ``beta`` (leg) are counted from the end of the stroke (see the
    module docstring); ``phi_grid`` counts the leg deflection from touchdown
    (``Delta beta - beta``).
    """

    foot_force_N: float  # F_c, Eq 6
    stroke_angle_rad: float  # Delta beta, Eq 5
    end_angle_rad: float  # u + phi
    rest_angle_rad: float  # u + phi - Delta beta
    delta_alpha_rad: float  # Delta alpha, Eq 14
    delta_alpha_event_rad: float  # the same from the ODE solver's event (a check of Eq 14)
    preload_force_N: float  # F_1,p, Eq 9
    spring_energy_J: float  # (F_max^2 - F_1,p^2) / (2 k): the energy stored over the stroke
    target_energy_J: float  # F_c * Y_d
    eta_E: float  # Eq 4 for the spring: E_el / (F_max * F_max / k)
    alpha: np.ndarray  # alpha_j = j * delta alpha, Eq 13 (j up to the last node below Delta alpha)
    beta: np.ndarray  # beta_j
    dg_dalpha: np.ndarray  # Eq 17 (r dbeta/dalpha)
    d2g_dalpha2: np.ndarray  # Eq 17, finite differences as in the paper
    gamma: np.ndarray  # Eq 16
    l_t: np.ndarray  # Eq 16
    profile: np.ndarray  # p_t of Eq 15 in the drum frame, shape (n, 2) [m]
    phi_grid: np.ndarray  # uniform leg deflection from touchdown, 0 .. Delta beta [rad]
    torque_Nm: np.ndarray  # drum torque at the leg, F_1 r_1 dalpha/dbeta, on phi_grid
    quasi_static_foot_force_N: np.ndarray  # torque / (s cos theta) on phi_grid
    eta_E_eff_quasi_static: float  # mean / max of the quasi-static foot force
    preload_torque_Nm: float  # M_0: drum torque at touchdown (phi = 0)
    eq27_preload_Nm: float  # least-squares M_0 of Eq 27 against the drum torque over the stroke
    eq27_rate_Nm_per_rad: float  # least-squares k of Eq 27
    profile_is_real: bool  # |dg/dalpha| < C_d everywhere (gamma real)
    min_centre_distance_margin_m: float  # min(C_d - |dg/dalpha|)
    profile_is_regular: bool  # l_t finite and positive everywhere

    @property
    def feasible(self) -> bool:
        return self.profile_is_real and self.profile_is_regular and self.preload_force_N >= 0.0

    def feasibility_report(self) -> dict[str, object]:
        return {
            "feasible": self.feasible,
            "preload_force_N": self.preload_force_N,
            "profile_is_real": self.profile_is_real,
            "min_centre_distance_margin_m": self.min_centre_distance_margin_m,
            "profile_is_regular": self.profile_is_regular,
        }

    def profile_at(self, drum_angle_rad: float) -> np.ndarray:
        """The profile rotated by a drum angle: Delta alpha closed (touchdown), 0 open (end)."""
        c, s = math.cos(drum_angle_rad), math.sin(drum_angle_rad)
        rot = np.array([[c, -s], [s, c]])
        return self.profile @ rot.T

    @cached_property
    def max_torque_rate_Nm_per_rad(self) -> float:
        """The steepest slope of the drum torque over the stroke, |dM/dvarphi| [N m/rad]."""
        return float(np.max(np.abs(np.diff(self.torque_Nm))) / (self.phi_grid[1]
                                                               - self.phi_grid[0]))

    def torque_at(self, phi: np.ndarray | float) -> np.ndarray:
        """Drum torque at the leg for a deflection from touchdown (linear interpolation)."""
        return np.interp(phi, self.phi_grid, self.torque_Nm)


def _rot(a: np.ndarray) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.stack([np.stack([c, -s], -1), np.stack([s, c], -1)], -2)


def synthesize(params: LanderParams, *, rtol: float = 1e-11, atol: float = 1e-13) -> VRDDesign:
    """Synthesise the drum for ``params`` (cached on the parameters that matter).

    Raises ValueError naming ``spring_max_force_N`` when the spring cannot store the stroke's
    energy ``F_c Y_d`` (the preload of Eq 9 would be negative), naming
    ``spring_pulley_radius_m`` and its valid range when the drum would turn by fewer than
    :data:`MIN_SYNTHESIS_STEPS` or more than :data:`MAX_SYNTHESIS_STEPS` synthesis steps over
    the stroke (with ``u = r_1 alpha``, Eqs 8 and 11 do not depend on ``r_1``: the rotation is
    ``Delta alpha = u_stroke / r_1``), and naming the drum's parameters when the synthesis
    overflows floating point. The check comes before any array of the profile is made.
    """
    key = (
        params.spring_max_force_N,
        params.spring_stiffness_N_per_m,
        params.leg_pulley_radius_m,
        params.spring_pulley_radius_m,
        params.drum_centre_distance_m,
        params.design_foot_force_N,
        params.leg_length_m,
        params.end_angle_rad,
        params.stroke_m,
        rtol,
        atol,
    )
    try:
        return _synthesize_cached(*key)
    except (OverflowError, FloatingPointError, ZeroDivisionError):
        given = ", ".join(f"{name} = {getattr(params, name)!r}" for name in _DRUM_FIELDS)
        raise ValueError(f"the drum synthesis overflows floating point for {given}; the drum "
                         "needs parameters of a physical scale") from None


@lru_cache(maxsize=64)
def _synthesize_cached(
    f_max: float,
    k: float,
    r: float,
    r1: float,
    c_d: float,
    f_c: float,
    s: float,
    end: float,
    y_d: float,
    rtol: float,
    atol: float,
) -> VRDDesign:
    d_beta = math.asin(math.sin(-end) + y_d / s) + end  # Eq 5
    target = f_c * y_d
    # The spring stores (F_max^2 - F_1p^2)/(2k) between preload and F_max; it must hold F_c Y_d.
    f1p_sq = f_max**2 - 2.0 * k * target
    if not (math.isfinite(f1p_sq) and math.isfinite(target) and d_beta > 0.0):
        raise OverflowError
    if f1p_sq < 0.0:
        need = math.sqrt(2.0 * k * target)
        raise ValueError(
            f"spring_max_force_N = {f_max!r} cannot store the stroke's energy F_c*Y_d = "
            f"{target:.6g} J with spring_stiffness_N_per_m = {k!r}; valid range [{need:.6g}, inf)"
        )
    alpha_limit = f_max / (k * r1)  # where F_1 of Eq 8 reaches zero

    def rhs(alpha, beta):  # Eq 11, alpha and beta counted back from the end of the stroke
        f1 = f_max - k * r1 * alpha  # Eq 8
        return [f1 * r1 / (f_c * s * math.cos(end - beta[0]))]

    def reached(alpha, beta):
        return beta[0] - d_beta

    reached.terminal = True  # type: ignore[attr-defined]  # solve_ivp reads an event's attributes
    reached.direction = 1  # type: ignore[attr-defined]
    with np.errstate(over="ignore"):  # (a drum of absurd scale: refused by the checks below)
        sol = solve_ivp(
            rhs,
            (0.0, alpha_limit),
            [0.0],
            method="RK45",  # Dormand-Prince, as in the paper
            rtol=rtol,
            atol=atol,
            dense_output=True,
            events=reached,
        )
    if sol.t_events[0].size == 0:
        raise ValueError(
            f"spring_max_force_N = {f_max!r} is too small for the drum to cover the stroke"
        )
    d_alpha_event = float(sol.t_events[0][0])
    steps = d_alpha_event / SYNTHESIS_STEP_RAD
    if not MIN_SYNTHESIS_STEPS <= steps <= MAX_SYNTHESIS_STEPS:
        u = r1 * d_alpha_event  # the cable paid out at the spring pulley, independent of r_1
        lo = u / (MAX_SYNTHESIS_STEPS * SYNTHESIS_STEP_RAD)
        hi = u / (MIN_SYNTHESIS_STEPS * SYNTHESIS_STEP_RAD)
        raise ValueError(
            f"spring_pulley_radius_m = {r1!r} turns the drum by Delta alpha = "
            f"{d_alpha_event:.6g} rad over the stroke (Eq 14), {steps:.6g} synthesis steps of "
            f"{SYNTHESIS_STEP_RAD:g} rad (Eq 13); the synthesis needs {MIN_SYNTHESIS_STEPS} to "
            f"{MAX_SYNTHESIS_STEPS}: with these spring_max_force_N, spring_stiffness_N_per_m, "
            f"design_foot_force_N, leg_length_m and stroke_m the valid range of "
            f"spring_pulley_radius_m is [{lo:.6g}, {hi:.6g}]"
        )
    n = int(math.floor(steps)) + 2  # one node beyond Delta beta
    alpha = np.arange(n) * SYNTHESIS_STEP_RAD  # Eq 13
    beta = sol.sol(alpha)[0]
    lam = int(np.searchsorted(beta, d_beta, side="right")) - 1  # last beta_lambda <= Delta beta
    d_alpha = alpha[lam] + (d_beta - beta[lam]) * (alpha[lam + 1] - alpha[lam]) / (
        beta[lam + 1] - beta[lam]
    )  # Eq 14
    f1p = f_max - k * r1 * d_alpha  # Eq 9
    spring_energy = (f_max**2 - f1p**2) / (2.0 * k)

    # Profile (Eqs 15-17) over the nodes that lie within the stroke.
    a = alpha[: lam + 1]
    b = beta[: lam + 1]
    dbeta = np.array([rhs(ai, [bi])[0] for ai, bi in zip(a, b, strict=True)])
    dg = r * dbeta
    d2g = np.gradient(dg, SYNTHESIS_STEP_RAD)
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):  # (an unreal profile)
        gamma = np.arccos(dg / c_d)
        l_t = c_d * np.sin(gamma) / (1.0 + d2g / np.sqrt(c_d**2 - dg**2))
    base = np.einsum("nij,j->ni", _rot(a), np.array([c_d, 0.0]))
    arm = np.einsum(
        "nij,njk,kl,l->ni", _rot(a), _rot(-gamma), _rot(np.array(-math.pi / 2)),
        np.array([1.0, 0.0]),
    )
    profile = base + arm * l_t[:, None]
    margin = float(np.min(c_d - np.abs(dg)))
    real = bool(margin > 0.0)
    regular = bool(np.all(np.isfinite(l_t)) and np.all(l_t > 0.0))

    # The drum torque at the leg on a uniform grid of deflection from touchdown.
    phi_grid = np.linspace(0.0, d_beta, TABLE_POINTS)
    beta_grid = d_beta - phi_grid
    alpha_grid = np.interp(beta_grid, beta, alpha)  # the drum angle for each leg angle
    f1_grid = f_max - k * r1 * alpha_grid
    dbeta_grid = f1_grid * r1 / (f_c * s * np.cos(end - sol.sol(alpha_grid)[0]))
    torque = f1_grid * r1 / dbeta_grid  # virtual work, Eq 7
    lever = s * np.cos(end - beta_grid)  # Eq 10
    foot_force = torque / lever
    eta_eff = float(np.trapezoid(foot_force, phi_grid) / d_beta / np.max(foot_force))
    design_matrix = np.stack([np.ones_like(phi_grid), phi_grid], 1)
    (m0_fit, k_fit), *_ = np.linalg.lstsq(design_matrix, torque, rcond=None)

    return VRDDesign(
        foot_force_N=f_c,
        stroke_angle_rad=d_beta,
        end_angle_rad=end,
        rest_angle_rad=end - d_beta,
        delta_alpha_rad=float(d_alpha),
        delta_alpha_event_rad=d_alpha_event,
        preload_force_N=float(f1p),
        spring_energy_J=float(spring_energy),
        target_energy_J=target,
        eta_E=float(spring_energy * k / f_max**2),
        alpha=a,
        beta=b,
        dg_dalpha=dg,
        d2g_dalpha2=d2g,
        gamma=gamma,
        l_t=l_t,
        profile=profile,
        phi_grid=phi_grid,
        torque_Nm=torque,
        quasi_static_foot_force_N=foot_force,
        eta_E_eff_quasi_static=eta_eff,
        preload_torque_Nm=float(torque[0]),
        eq27_preload_Nm=float(m0_fit),
        eq27_rate_Nm_per_rad=float(k_fit),
        profile_is_real=real,
        min_centre_distance_margin_m=margin,
        profile_is_regular=regular,
    )
