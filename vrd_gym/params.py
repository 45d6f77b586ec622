"""Physical parameters of the one-third lander model (the bottom layer of vrd-gym).

One frozen, validated dataclass, :class:`LanderParams`, holds everything the physics needs. Its
defaults are the reference design of Table 2 of Seriani, "A New Mechanism for Soft Landing in
Robotic Space Exploration" (the paper), completed where the paper is silent (each such value is
marked *interpretation* and discussed in ``docs/model.md``).

Units are SI throughout; angles given in degrees carry ``_deg`` in their name, everything else is
radians. Paper symbols are given next to each field.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass, fields, replace
from typing import Any

__all__ = [
    "GRAVITY_PRESETS",
    "MAX_TOUCHDOWN_SPEED_M_S",
    "OPTIONAL_FIELDS",
    "SPRING_MODELS",
    "LanderParams",
    "ParamsCache",
    "resolve_gravity",
]

#: Surface gravity of bodies a small lander may visit [m/s^2]. Earth uses the paper's 9.81.
GRAVITY_PRESETS: dict[str, float] = {
    "earth": 9.81,
    "mars": 3.721,
    "venus": 8.87,
    "moon": 1.62,
    "titan": 1.352,
    "europa": 1.315,
    "ceres": 0.28,
}

#: Spring models of Sec 3.3: (A) linear, (B) preloaded, (C) preloaded with zero stiffness,
#: (D) VRD as the synthesised drum ("vrd", default) and as the paper's Eq 27 approximation.
SPRING_MODELS: tuple[str, ...] = (
    "vrd",
    "vrd-eq27",
    "linear",
    "preloaded",
    "preloaded-zero-stiffness",
)

# Defaults of the Table 4 passive configurations (the paper's fitted lambda_1 values), used when
# the spring's torque parameters are not given. Table 3: "linear preloaded" has M_0 = 1 N m.
_TABLE4_SPRING_DEFAULTS: dict[str, tuple[float, float]] = {
    # model: (preload M_0 [N m], rate k [N m/rad])
    "linear": (0.0, 6.59),
    "preloaded": (1.0, 3.64),
    "preloaded-zero-stiffness": (2.27, 0.0),
}

#: The fastest touchdown the model takes [m/s] (``touchdown_velocity_m_s``, or sqrt(2 g H) from
#: ``drop_height_m`` and ``gravity_m_s2``): thirty times the fastest landing of the paper's
#: Table 5 (3.4 m/s), a deceleration of about 4000 g over Table 2's 0.13 m stroke. Far beyond
#: what the leg is for, and it keeps every derived energy and deceleration a finite number.
MAX_TOUCHDOWN_SPEED_M_S = 100.0

#: The fields that take ``None`` (a default computed from the others); every other field but
#: ``spring_model`` and ``damped`` must be a real number.
OPTIONAL_FIELDS: frozenset[str] = frozenset(
    {"leg_inertia_kgm2", "touchdown_velocity_m_s", "spring_preload_Nm", "spring_rate_Nm_per_rad"}
)

# Table 2: E_d = (m/3) g H and F_y = E_d / Y_d, the constant foot force the drum is synthesised for.
_TABLE2_FOOT_FORCE_N = (0.9 / 3.0) * 9.81 * 0.5 / 0.13


def resolve_gravity(value: float | str) -> float:
    """Return a gravity in m/s^2 from a number or a preset name of :data:`GRAVITY_PRESETS`."""
    if isinstance(value, str):
        key = value.strip().lower()
        if key in GRAVITY_PRESETS:
            return GRAVITY_PRESETS[key]
        try:
            value = float(key)
        except ValueError:
            names = ", ".join(GRAVITY_PRESETS)
            raise ValueError(
                f"gravity must be a positive number in m/s^2 or one of {names}; got {value!r}"
            ) from None
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        names = ", ".join(GRAVITY_PRESETS)
        raise ValueError(
            f"gravity must be a positive number in m/s^2 or one of {names}; got {value!r}")
    return float(value)


@dataclass(frozen=True)
class _Range:
    low: float
    high: float = math.inf
    low_open: bool = False  # True: the value must be strictly above `low`
    high_open: bool = False

    def contains(self, x: float) -> bool:
        above = x > self.low if self.low_open else x >= self.low
        below = x < self.high if self.high_open else x <= self.high
        return above and below

    def describe(self) -> str:
        lo = "(" if self.low_open else "["
        hi = ")" if self.high_open or math.isinf(self.high) else "]"
        high = "inf" if math.isinf(self.high) else f"{self.high:g}"
        return f"{lo}{self.low:g}, {high}{hi}"


@dataclass(frozen=True)
class LanderParams:
    """Every physical parameter of one leg of the lander, with Table 2 as the default.

    The dynamics are those of one leg carrying a third of the chassis (three-fold symmetry,
    Sec 3.2): ``lander_mass_kg`` is the whole lander's chassis mass ``m`` and the model carries
    ``m/3`` on the leg (:attr:`chassis_mass_per_leg_kg`).

    All values are validated on construction; an invalid one raises :class:`ValueError` naming
    the parameter, its value and its valid range: a number field takes a real number (not a
    bool, a string or None, except the fields of :data:`OPTIONAL_FIELDS`), finite and within its
    range; the touchdown speed (given, or sqrt(2 g H)) is at most
    :data:`MAX_TOUCHDOWN_SPEED_M_S` (0 is a set-down at rest: the physics takes it, the
    environments, whose reward is normalised by the drop, do not), and every derived quantity
    the physics uses must be a finite number. Whether the VRD drum can be synthesised, and
    whether an integrator step resolves the lander, is checked where the drum and the step are
    known (:func:`vrd_gym.physics.synthesis.synthesize`, :class:`vrd_gym.simulation.LanderBatch`).
    Use :meth:`replace` for variations.
    """

    # --- the VRD spring and drum (Table 2, Sec 3.1) -----------------------------------------
    spring_max_force_N: float = 220.0  # F_max, Eq 8
    spring_stiffness_N_per_m: float = 14_700.0  # k, Eq 8
    leg_pulley_radius_m: float = 0.05  # r (FRP2 on the leg), Eq 12
    spring_pulley_radius_m: float = 0.0032  # r_1 (FRP1 on the drum), Eq 7
    drum_centre_distance_m: float = 0.02  # C_d of Eq 16, read as Table 2's w (interpretation)
    design_foot_force_N: float = _TABLE2_FOOT_FORCE_N  # F_c = F_y = E_d / Y_d, Eq 6 (Table 2)
    # --- masses and the leg (Table 2, Sec 3.2) ----------------------------------------------
    lander_mass_kg: float = 0.9  # m, whole chassis; m/3 per leg
    leg_mass_kg: float = 0.02  # m_l
    leg_length_m: float = 0.2527  # s = ||T - P||, hinge to foot
    leg_mass_position: float = 0.5  # hinge-to-CoM distance / s (not given by the paper)
    leg_inertia_kgm2: float | None = None  # about the leg's CoM; None: slender rod m_l s^2 / 12
    # phi: leg angle to the horizontal at full stroke (negative: below)
    end_angle_deg: float = -20.0
    u_deg: float = 0.0  # u of Eqs 5 and 10 (not given by the paper)
    stroke_m: float = 0.13  # Y_d: vertical hinge travel over the full stroke, Eq 5
    # --- the drop -----------------------------------------------------------------------------
    drop_height_m: float = 0.5  # H: foot height above the ground at release
    touchdown_velocity_m_s: float | None = None  # overrides H when given: sqrt(2 g H)
    gravity_m_s2: float = 9.81  # g
    # --- damping, ground and friction (Table 2, Eq 24) ---------------------------------------
    hinge_damping_Nms_per_rad: float = 0.01  # c: viscous hinge damping (printed in Ns/m)
    damped: bool = True  # False: the undamped configurations of Table 4 (c = 0)
    ground_stiffness_N_per_m: float = 4000.0  # k_gd
    ground_damping_Ns_per_m: float = 0.4  # c_gd (printed in Nms)
    ground_friction: float = 0.0  # mu_gd, Coulomb
    friction_velocity_tolerance_m_s: float = 0.01  # v_mu,tol (not given by the paper)
    # --- the spring model (Sec 3.3) ------------------------------------------------------------
    spring_model: str = "vrd"  # one of SPRING_MODELS
    spring_preload_Nm: float | None = None  # M_0 of Eqs 26-27; None: model default
    spring_rate_Nm_per_rad: float | None = None  # k_lin of Eq 25 or k of Eqs 26-27; None: default
    preload_sharpness_per_rad: float = 500.0  # f of Eqs 26-27 (not given by the paper)
    end_stop_stiffness_Nm_per_rad: float = 300.0  # stop beyond the full stroke
    end_stop_damping_Nms_per_rad: float = 0.1

    # validation ranges (parameter -> valid range); masses strictly positive, etc.
    _RANGES = {
        "spring_max_force_N": _Range(0.0, low_open=True),
        "spring_stiffness_N_per_m": _Range(0.0, low_open=True),
        "leg_pulley_radius_m": _Range(0.0, low_open=True),
        "spring_pulley_radius_m": _Range(0.0, low_open=True),
        "drum_centre_distance_m": _Range(0.0, low_open=True),
        "design_foot_force_N": _Range(0.0, low_open=True),
        "lander_mass_kg": _Range(0.0, low_open=True),
        "leg_mass_kg": _Range(0.0, low_open=True),
        "leg_length_m": _Range(0.0, low_open=True),
        "leg_mass_position": _Range(0.0, 1.0, low_open=True),
        "leg_inertia_kgm2": _Range(0.0),
        "end_angle_deg": _Range(-90.0, 90.0, low_open=True, high_open=True),
        "u_deg": _Range(-90.0, 90.0, low_open=True, high_open=True),
        "stroke_m": _Range(0.0, low_open=True),
        "drop_height_m": _Range(0.0),
        "touchdown_velocity_m_s": _Range(0.0, MAX_TOUCHDOWN_SPEED_M_S),
        "gravity_m_s2": _Range(0.0, low_open=True),
        "hinge_damping_Nms_per_rad": _Range(0.0),
        "ground_stiffness_N_per_m": _Range(0.0, low_open=True),
        # (10^4 times the critical damping of Table 2's ground; far beyond, the contact's
        # implicit damping solve loses its precision)
        "ground_damping_Ns_per_m": _Range(0.0, 1e6),
        # (ten times any pair of materials; a foot locks from about 0.58, docs/model.md §10)
        "ground_friction": _Range(0.0, 10.0),
        "friction_velocity_tolerance_m_s": _Range(0.0, low_open=True),
        "spring_preload_Nm": _Range(0.0),
        "spring_rate_Nm_per_rad": _Range(0.0),
        "preload_sharpness_per_rad": _Range(0.0, low_open=True),
        "end_stop_stiffness_Nm_per_rad": _Range(0.0, low_open=True),
        "end_stop_damping_Nms_per_rad": _Range(0.0),
    }

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if f.name == "spring_model":
                if value not in SPRING_MODELS:
                    raise ValueError(
                        f"spring_model must be one of {', '.join(SPRING_MODELS)}; got {value!r}"
                    )
                continue
            if f.name == "damped":
                if not isinstance(value, bool):
                    raise ValueError(f"damped must be True or False; got {value!r}")
                continue
            rng = self._RANGES[f.name]
            if value is None and f.name in OPTIONAL_FIELDS:
                continue
            if isinstance(value, bool) or not isinstance(value, numbers.Real):
                none = " or None" if f.name in OPTIONAL_FIELDS else ""
                raise ValueError(f"{f.name} must be a number{none} in {rng.describe()}; got "
                                 f"{value!r}")
            x = float(value)
            if not math.isfinite(x) or not rng.contains(x):
                raise ValueError(
                    f"{f.name} = {value!r} is outside its valid range {rng.describe()}")
            object.__setattr__(self, f.name, x)
        self._check_spring_arguments()
        self._check_geometry()
        self._check_drop()

    # ------------------------------------------------------------------ validation helpers --
    def _check_spring_arguments(self) -> None:
        model = self.spring_model
        if model == "vrd":
            for name in ("spring_preload_Nm", "spring_rate_Nm_per_rad"):
                if getattr(self, name) is not None:
                    raise ValueError(
                        f"{name} = {getattr(self, name)!r} is not used by spring_model 'vrd' "
                        "(the synthesised drum sets its torque); valid: None"
                    )
        if model == "linear" and self.spring_preload_Nm not in (None, 0.0):
            raise ValueError(
                f"spring_preload_Nm = {self.spring_preload_Nm!r} is not allowed for the linear "
                "spring (Eq 25 has no preload); valid range [0, 0]"
            )
        if model == "preloaded-zero-stiffness" and self.spring_rate_Nm_per_rad not in (None, 0.0):
            raise ValueError(
                f"spring_rate_Nm_per_rad = {self.spring_rate_Nm_per_rad!r} is not allowed for "
                "'preloaded-zero-stiffness'; valid range [0, 0]"
            )

    def _check_geometry(self) -> None:
        # Eq 5 needs sin(-phi-u) + Y_d/s <= 1 for the leg to reach the start of the stroke.
        end = math.radians(self.end_angle_deg + self.u_deg)
        arg = math.sin(-end) + self.stroke_m / self.leg_length_m
        if end >= 0.0:
            raise ValueError(
                f"end_angle_deg + u_deg = {self.end_angle_deg + self.u_deg!r} must be below the "
                "horizontal; valid range (-90, 0)"
            )
        if arg >= 1.0:
            y_max = self.leg_length_m * (1.0 - math.sin(-end))
            raise ValueError(
                f"stroke_m = {self.stroke_m!r} has no solution of Eq 5 for leg_length_m = "
                f"{self.leg_length_m!r} and end angle {self.end_angle_deg + self.u_deg!r} deg; "
                f"valid range (0, {y_max:.6g})"
            )

    def _check_drop(self) -> None:
        # the touchdown speed, and every derived quantity the physics reads, finite
        v = self.touchdown_speed_m_s
        if self.touchdown_velocity_m_s is None and not v <= MAX_TOUCHDOWN_SPEED_M_S:
            h_max = MAX_TOUCHDOWN_SPEED_M_S**2 / (2.0 * self.gravity_m_s2)
            raise ValueError(
                f"drop_height_m = {self.drop_height_m!r} with gravity_m_s2 = "
                f"{self.gravity_m_s2!r} gives a touchdown speed sqrt(2 g H) = {v:.6g} m/s, "
                f"above the model's {MAX_TOUCHDOWN_SPEED_M_S:g} m/s; valid range of "
                f"drop_height_m (0, {h_max:.6g}]"
            )
        def derived() -> dict[str, tuple[float, bool]]:  # what: (value, may be zero)
            return {
                "the full-stroke angle Delta beta (Eq 5)": (self.stroke_angle_rad, False),
                "the available stroke": (self.available_stroke_m, False),
                "the touchdown time v/g": (self.touchdown_time_s, True),
                "the effective drop height v^2/(2 g)": (self.effective_drop_height_m, True),
                "the best possible deceleration v^2/(2 Y)": (
                    self.best_possible_deceleration_m_s2, True),
                "the chassis weight (m/3) g": (
                    self.chassis_mass_per_leg_kg * self.gravity_m_s2, False),
                "the leg's inertia about its hinge m_l a^2 + I": (
                    self.leg_mass_kg * self.leg_com_distance_m * self.leg_com_distance_m
                    + self.leg_inertia_about_com_kgm2, False),
            }

        try:
            values = derived()
        except (OverflowError, ZeroDivisionError):
            values = {"a derived quantity": (math.inf, False)}
        for what, (value, zero_ok) in values.items():
            if not (math.isfinite(value) and (value > 0.0 or (zero_ok and value == 0.0))):
                raise ValueError(
                    f"{what} = {value!r} is not a positive finite number for these parameters "
                    f"(drop_height_m = {self.drop_height_m!r}, touchdown_velocity_m_s = "
                    f"{self.touchdown_velocity_m_s!r}, gravity_m_s2 = {self.gravity_m_s2!r}, "
                    f"lander_mass_kg = {self.lander_mass_kg!r}, leg_mass_kg = "
                    f"{self.leg_mass_kg!r}, leg_length_m = {self.leg_length_m!r}, stroke_m = "
                    f"{self.stroke_m!r}, leg_inertia_kgm2 = {self.leg_inertia_kgm2!r})"
                )

    # --------------------------------------------------------------------- derived values --
    @property
    def chassis_mass_per_leg_kg(self) -> float:
        """m/3: the share of the chassis carried by one leg."""
        return self.lander_mass_kg / 3.0

    @property
    def total_mass_per_leg_kg(self) -> float:
        """m/3 + m_l."""
        return self.chassis_mass_per_leg_kg + self.leg_mass_kg

    @property
    def leg_com_distance_m(self) -> float:
        """Hinge to leg-CoM distance a = leg_mass_position * s."""
        return self.leg_mass_position * self.leg_length_m

    @property
    def leg_inertia_about_com_kgm2(self) -> float:
        """The leg's rotational inertia about its CoM (slender rod m_l s^2 / 12 by default)."""
        if self.leg_inertia_kgm2 is not None:
            return self.leg_inertia_kgm2
        return self.leg_mass_kg * self.leg_length_m * self.leg_length_m / 12.0

    @property
    def end_angle_rad(self) -> float:
        """phi + u: the leg's angle to the horizontal at full stroke (negative: below it)."""
        return math.radians(self.end_angle_deg + self.u_deg)

    @property
    def stroke_angle_rad(self) -> float:
        """Delta beta of Eq 5: the leg rotation over the full stroke."""
        end = self.end_angle_rad
        return math.asin(math.sin(-end) + self.stroke_m / self.leg_length_m) + end

    @property
    def rest_angle_rad(self) -> float:
        """theta_0 = phi + u - Delta beta: the leg angle at rest (touchdown), Eq 10 at beta = 0."""
        return self.end_angle_rad - self.stroke_angle_rad

    @property
    def effective_hinge_damping(self) -> float:
        """c in force: ``hinge_damping_Nms_per_rad`` if damped, else 0."""
        return self.hinge_damping_Nms_per_rad if self.damped else 0.0

    @property
    def touchdown_speed_m_s(self) -> float:
        """|y_dot| at touchdown: the given velocity, or sqrt(2 g H) of the analytic free fall."""
        if self.touchdown_velocity_m_s is not None:
            return self.touchdown_velocity_m_s
        return math.sqrt(2.0 * self.gravity_m_s2 * self.drop_height_m)

    @property
    def effective_drop_height_m(self) -> float:
        """H, or v^2 / (2 g) when the touchdown velocity is given."""
        if self.touchdown_velocity_m_s is not None:
            return self.touchdown_velocity_m_s**2 / (2.0 * self.gravity_m_s2)
        return self.drop_height_m

    @property
    def touchdown_time_s(self) -> float:
        """Time of the analytic free fall from release to touchdown."""
        return self.touchdown_speed_m_s / self.gravity_m_s2

    @property
    def available_stroke_m(self) -> float:
        """The chassis travel over the full leg stroke, s (sin(-theta_0) - sin(-phi-u)) = Y_d."""
        return self.leg_length_m * (math.sin(-self.rest_angle_rad) - math.sin(-self.end_angle_rad))

    @property
    def best_possible_deceleration_m_s2(self) -> float:
        """The lowest constant deceleration that stops this drop within the full stroke, v^2/(2 Y).

        Eq 30 with the available stroke: it depends only on the drop and the leg's geometry,
        never on how a landing went.
        """
        return self.touchdown_speed_m_s**2 / (2.0 * self.available_stroke_m)

    @property
    def sticking_friction(self) -> float:
        """mu*: the ground friction from which a foot that touches down sticks, so that the leg
        never compresses (the friction lock of docs/model.md §10).

        With the foot held and the leg at rest at theta_0 (where the spring's torque is still
        zero), the leg's torque balance about the hinge asks the ground for a tangential force
        ``|F_t| = F_n (cos theta_0 (1 - m_l a / (s M_t)))/|sin theta_0|`` (``M_t = m/3 + m_l``:
        the leg's own inertia, carried down with the decelerating hinge, takes part of the
        torque); Coulomb friction supplies it while ``mu >= |F_t| / F_n``, whatever the load:
        ``mu* = cot|theta_0| (1 - m_l a / (s M_t))``, 0.584 for Table 2 (cot|theta_0| = 0.603
        for a massless leg). Exact for a friction band ``v_mu,tol`` -> 0; with the default band
        the foot creeps, the spring's preload engages and the leg locks from a lower friction
        (about 0.55 for the Table 2 drop)."""
        th = self.rest_angle_rad
        share = self.leg_mass_kg * self.leg_com_distance_m / (
            self.leg_length_m * self.total_mass_per_leg_kg)
        return math.cos(th) * (1.0 - share) / abs(math.sin(th))

    def spring_torque_parameters(self) -> tuple[float, float]:
        """(M_0, k) of the parametric springs (Eqs 25-27), with the Table 4 defaults.

        For ``vrd-eq27`` the defaults come from the synthesised drum (see
        :func:`vrd_gym.physics.synthesis.synthesize`); this method returns ``nan`` for a
        missing one so that the caller resolves it.
        """
        model = self.spring_model
        if model == "vrd":
            return (math.nan, math.nan)
        if model == "vrd-eq27":
            m0 = math.nan if self.spring_preload_Nm is None else self.spring_preload_Nm
            k = math.nan if self.spring_rate_Nm_per_rad is None else self.spring_rate_Nm_per_rad
            return (m0, k)
        d_m0, d_k = _TABLE4_SPRING_DEFAULTS[model]
        m0 = d_m0 if self.spring_preload_Nm is None else self.spring_preload_Nm
        k = d_k if self.spring_rate_Nm_per_rad is None else self.spring_rate_Nm_per_rad
        return (m0, k)

    def replace(self, **changes: Any) -> LanderParams:
        """A copy with some fields changed (validated again)."""
        unknown = set(changes) - {f.name for f in fields(self)}
        if unknown:
            raise ValueError(f"unknown parameter(s): {', '.join(sorted(unknown))}")
        return replace(self, **changes)

    def to_dict(self) -> dict[str, Any]:
        """All fields as a plain dict (JSON-serialisable)."""
        return {f.name: getattr(self, f.name) for f in fields(self)}

    @classmethod
    def field_names(cls) -> tuple[str, ...]:
        return tuple(f.name for f in fields(cls))


class ParamsCache:
    """What a function gives for a LanderParams object, kept for the same object.

    Keyed on the object's identity (hashing every field would cost more than most lookups
    save), and an entry holds its object, so an id cannot be reused while it is cached. A fixed
    domain hands out one object per episode, so its resets hit; a randomised one misses, and the
    cache is emptied once it holds ``size`` entries.
    """

    def __init__(self, make, size: int = 64):
        self._make = make
        self._size = size
        self._entries: dict[int, tuple[LanderParams, object]] = {}

    def __call__(self, params: LanderParams):
        hit = self._entries.get(id(params))
        if hit is None or hit[0] is not params:
            if len(self._entries) >= self._size:
                self._entries.clear()
            hit = self._entries[id(params)] = (params, self._make(params))
        return hit[1]
