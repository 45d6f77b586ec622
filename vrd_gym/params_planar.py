"""Physical parameters of the planar (3 d.o.f.) three-legged lander (the params layer).

:class:`PlanarLanderParams` holds a :class:`~vrd_gym.params.LanderParams` for everything one leg
is made of (the VRD drum and the spring models A-D, the hinge damper, the end stop, the leg's
mass and inertia, the ground, gravity and the vertical touchdown speed) and adds what only the
whole lander has: the chassis (its pitch inertia, the height of its centre of mass, the
corners it crashes on), where the legs are hinged, and how it meets the ground (slope,
horizontal velocity, pitch and pitch rate at touchdown, soil). None of these is given by the
paper; the defaults are documented in ``docs/planar_model.md`` §2 and below.

Units are SI; angles given in degrees carry ``_deg`` in their name. Sign conventions (see
``docs/planar_model.md`` §1): x is horizontal in the plane of symmetry, positive towards leg 1;
the pitch turns the body counter-clockwise seen with x to the right and up the page (a positive
pitch lifts leg 1); a positive slope falls towards +x, so that leg 1 stands downhill (legs listed
from downhill to uphill: the 1-2 landing mode), a negative one puts legs 2-3 downhill (2-1).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields, replace
from typing import Any

from .params import LanderParams, _Range

__all__ = ["SOIL_MODELS", "PlanarLanderParams"]

#: Ground models of the planar lander: ``paper`` (the paper's spring-damper, Eq 24, nearly
#: elastic) and ``plastic`` (Walton & Braun's partially latching spring: loading at the paper's
#: stiffness, unloading stiffer, leaving a permanent dent; coefficient of restitution e).
SOIL_MODELS: tuple[str, ...] = ("paper", "plastic")

#: The coefficient of restitution of the ``plastic`` soil when none is given (loose regolith).
DEFAULT_PLASTIC_RESTITUTION = 0.5

# A 1U-class body (the paper's conclusion names "U-class cubesat-sized landers"): a cylinder of
# 7 cm radius, 10 cm tall, whose bottom face carries the three hinges at its rim.
_CHASSIS_RADIUS_M = 0.07
_CHASSIS_HEIGHT_M = 0.10


@dataclass(frozen=True)
class PlanarLanderParams:
    """Every parameter of the three-legged lander moving in its plane of symmetry.

    ``leg`` describes each of the three identical legs and the ground exactly as the one-third
    model does (its ``lander_mass_kg`` is the whole chassis' mass m, its ``touchdown_speed_m_s``
    the vertical speed at touchdown). Everything is validated on construction; an invalid value
    raises :class:`ValueError` naming the field, its value and its valid range. Use
    :meth:`replace` (planar fields) and :meth:`with_leg` (leg fields) for variations.
    """

    leg: LanderParams = field(default_factory=LanderParams)
    # --- the chassis (not given by the paper) -----------------------------------------------
    hinge_radius_m: float = _CHASSIS_RADIUS_M  # r_h: lander axis to each leg's hinge
    chassis_com_height_m: float = 0.5 * _CHASSIS_HEIGHT_M  # h: chassis CoM above the hinge plane
    chassis_pitch_inertia_kgm2: float | None = None  # I_c about the CoM; None: solid cylinder
    chassis_radius_m: float = _CHASSIS_RADIUS_M  # R_c: the rim, whose corners touch on a crash
    chassis_bottom_m: float = 0.0  # the chassis' bottom face above the hinge plane
    chassis_top_m: float = _CHASSIS_HEIGHT_M  # its top face above the hinge plane
    leg_axial_inertia_kgm2: float = 1.6e-7  # each leg about its own axis (a 4 mm radius rod)
    # --- the touchdown (the paper's landing is flat, vertical and level) ----------------------
    slope_deg: float = 0.0  # alpha: > 0 falls towards leg 1 (1-2 mode), < 0 towards legs 2-3
    touchdown_horizontal_velocity_m_s: float = 0.0  # v_x, towards leg 1 when positive
    touchdown_pitch_deg: float = 0.0  # psi at the nominal touchdown; > 0 lifts leg 1
    touchdown_pitch_rate_deg_s: float = 0.0  # psi', constant during the fall
    # --- the ground ---------------------------------------------------------------------------
    soil_model: str = "paper"  # one of SOIL_MODELS
    soil_restitution: float | None = None  # e of the plastic soil; None: 0.5 (plastic), 1 (paper)
    # --- what counts as settled ---------------------------------------------------------------
    settle_speed_m_s: float = 0.01  # CoM speed below which the lander may count as at rest
    settle_pitch_rate_deg_s: float = 1.0  # and pitch rate

    _RANGES = {
        "hinge_radius_m": _Range(0.0),
        "chassis_com_height_m": _Range(-1.0, 1.0),
        "chassis_pitch_inertia_kgm2": _Range(0.0, low_open=True),
        "chassis_radius_m": _Range(0.0),
        "chassis_bottom_m": _Range(-1.0, 1.0),
        "chassis_top_m": _Range(-1.0, 1.0),
        "leg_axial_inertia_kgm2": _Range(0.0),
        "slope_deg": _Range(-60.0, 60.0, low_open=True, high_open=True),
        "touchdown_horizontal_velocity_m_s": _Range(-10.0, 10.0),
        "touchdown_pitch_deg": _Range(-45.0, 45.0, low_open=True, high_open=True),
        "touchdown_pitch_rate_deg_s": _Range(-360.0, 360.0),
        "soil_restitution": _Range(0.0, 1.0, low_open=True),
        "settle_speed_m_s": _Range(0.0, low_open=True),
        "settle_pitch_rate_deg_s": _Range(0.0, low_open=True),
    }

    def __post_init__(self) -> None:
        if not isinstance(self.leg, LanderParams):
            raise ValueError(f"leg must be a LanderParams; got {self.leg!r}")
        if self.soil_model not in SOIL_MODELS:
            raise ValueError(
                f"soil_model must be one of {', '.join(SOIL_MODELS)}; got {self.soil_model!r}")
        for f in fields(self):
            if f.name in ("leg", "soil_model"):
                continue
            value = getattr(self, f.name)
            if value is None:
                continue
            try:
                x = float(value)
            except (TypeError, ValueError):
                raise ValueError(f"{f.name} must be a number; got {value!r}") from None
            rng = self._RANGES[f.name]
            if not math.isfinite(x) or not rng.contains(x):
                raise ValueError(
                    f"{f.name} = {value!r} is outside its valid range {rng.describe()}")
            object.__setattr__(self, f.name, x)
        self._check_soil()
        self._check_chassis()

    def _check_soil(self) -> None:
        e = self.soil_restitution
        if self.soil_model == "paper" and e is not None and e != 1.0:
            raise ValueError(
                f"soil_restitution = {e!r} is not used by soil_model 'paper' (the paper's "
                "spring-damper); valid: None or 1, or choose soil_model 'plastic'")

    def _check_chassis(self) -> None:
        if not self.chassis_top_m > self.chassis_bottom_m:
            raise ValueError(
                f"chassis_top_m = {self.chassis_top_m!r} must lie above chassis_bottom_m = "
                f"{self.chassis_bottom_m!r}; valid range ({self.chassis_bottom_m!r}, 1]")
        # the chassis must clear the ground while the legs run their stroke: its bottom above
        # the feet at full stroke (else every landing would crash before it bottoms out)
        clearance = self.leg.leg_length_m * math.sin(-self.leg.end_angle_rad)
        if not self.chassis_bottom_m > -clearance:
            raise ValueError(
                f"chassis_bottom_m = {self.chassis_bottom_m!r} lies below the feet at full stroke; "
                f"valid range ({-clearance:.6g}, {self.chassis_top_m!r})")
        i_q = self.leg.leg_inertia_about_com_kgm2
        if self.leg_axial_inertia_kgm2 > 2.0 * i_q:  # a rigid body's triangle inequality
            raise ValueError(
                f"leg_axial_inertia_kgm2 = {self.leg_axial_inertia_kgm2!r} exceeds twice the leg's "
                f"transverse inertia (no rigid body has it); valid range [0, {2.0 * i_q:.6g}]")

    # --------------------------------------------------------------------- derived values --
    @property
    def chassis_mass_kg(self) -> float:
        """m: the whole chassis (Table 2: 0.9 kg)."""
        return self.leg.lander_mass_kg

    @property
    def total_mass_kg(self) -> float:
        """m + 3 m_l."""
        return self.leg.lander_mass_kg + 3.0 * self.leg.leg_mass_kg

    @property
    def chassis_pitch_inertia(self) -> float:
        """I_c about the chassis' CoM [kg m^2]: given, or that of a solid cylinder."""
        if self.chassis_pitch_inertia_kgm2 is not None:
            return self.chassis_pitch_inertia_kgm2
        r = self.chassis_radius_m
        h = self.chassis_top_m - self.chassis_bottom_m
        return self.chassis_mass_kg * (3.0 * r * r + h * h) / 12.0

    @property
    def chassis_yaw_inertia(self) -> float:
        """The chassis' inertia about its axis (solid cylinder; enters only the 3D model)."""
        r = self.chassis_radius_m
        return max(0.5 * self.chassis_mass_kg * r * r, 1e-9)

    @property
    def slope_rad(self) -> float:
        return math.radians(self.slope_deg)

    @property
    def pitch_rad(self) -> float:
        return math.radians(self.touchdown_pitch_deg)

    @property
    def pitch_rate_rad_s(self) -> float:
        return math.radians(self.touchdown_pitch_rate_deg_s)

    @property
    def settle_pitch_rate_rad_s(self) -> float:
        return math.radians(self.settle_pitch_rate_deg_s)

    @property
    def restitution(self) -> float:
        """e of the soil: 1 for the paper's ground, else the plastic soil's (0.5 by default)."""
        if self.soil_model == "paper":
            return 1.0
        if self.soil_restitution is None:
            return DEFAULT_PLASTIC_RESTITUTION
        return self.soil_restitution

    @property
    def soil_unloading_stiffness_N_per_m(self) -> float:
        """k_gd / e^2: the plastic soil's unloading stiffness (= k_gd for the paper's ground)."""
        e = self.restitution
        return self.leg.ground_stiffness_N_per_m / (e * e)

    def static_tipping_slope_rad(self, downhill: str = "leg1") -> float:
        """The slope at which the undeflected lander, resting on all three feet, tips over.

        The lander tips when the vertical through its centre of mass passes the downhill
        support: foot 1 (``downhill='leg1'``, radial distance rho from the axis) or the line
        through feet 2 and 3 (``'legs23'``, rho/2). With the centre of mass H above the plane
        of the feet, tan(alpha) = rho / H or rho / (2 H). Legs at their rest angle.
        """
        leg = self.leg
        th0 = leg.rest_angle_rad
        rho = self.hinge_radius_m + leg.leg_length_m * math.cos(th0)
        depth = -leg.leg_length_m * math.sin(th0)  # hinge plane above the feet
        a = leg.leg_com_distance_m
        ml, mc = leg.leg_mass_kg, self.chassis_mass_kg
        height = (mc * (depth + self.chassis_com_height_m)
                  + 3.0 * ml * (depth + a * math.sin(th0))) / self.total_mass_kg
        if downhill == "leg1":
            return math.atan(rho / height)
        if downhill == "legs23":
            return math.atan(0.5 * rho / height)
        raise ValueError(f"downhill must be 'leg1' or 'legs23'; got {downhill!r}")

    # ------------------------------------------------------------------------- variations --
    def replace(self, **changes: Any) -> PlanarLanderParams:
        """A copy with some planar fields changed (validated again)."""
        unknown = set(changes) - set(self.field_names())
        if unknown:
            raise ValueError(f"unknown planar parameter(s): {', '.join(sorted(unknown))}")
        return replace(self, **changes)

    def with_leg(self, **leg_changes: Any) -> PlanarLanderParams:
        """A copy whose ``leg`` has some fields changed (validated again)."""
        return replace(self, leg=self.leg.replace(**leg_changes))

    @classmethod
    def from_flat(cls, **changes: Any) -> PlanarLanderParams:
        """Build from one flat set of fields, planar and leg (LanderParams) names mixed."""
        planar = set(cls.field_names()) - {"leg"}
        leg_names = set(LanderParams.field_names())
        unknown = set(changes) - planar - leg_names
        if unknown:
            raise ValueError(f"unknown parameter(s): {', '.join(sorted(unknown))}")
        leg = LanderParams(**{k: v for k, v in changes.items() if k in leg_names})
        return cls(leg=leg, **{k: v for k, v in changes.items() if k in planar})

    def to_dict(self) -> dict[str, Any]:
        """All fields as a plain dict (JSON-serialisable); the leg's under ``leg``."""
        out: dict[str, Any] = {f.name: getattr(self, f.name) for f in fields(self)}
        out["leg"] = self.leg.to_dict()
        return out

    @classmethod
    def field_names(cls) -> tuple[str, ...]:
        return tuple(f.name for f in fields(cls))
