"""PlanarLanderParams: defaults, derived values, validation, and property tests of the planar
core."""

import math
from dataclasses import fields

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from vrd_gym.params import SPRING_MODELS, LanderParams
from vrd_gym.params_planar import SOIL_MODELS, PlanarLanderParams
from vrd_gym.physics.planar_metrics import BOOL_METRICS, METRIC_NAMES
from vrd_gym.simulation_planar import simulate_planar_landing


def test_defaults_and_derived_values():
    p = PlanarLanderParams()
    assert p.leg == LanderParams()
    assert p.chassis_mass_kg == 0.9 and p.total_mass_kg == pytest.approx(0.96)
    # a solid cylinder of 7 cm radius and 10 cm height
    assert p.chassis_pitch_inertia == pytest.approx(0.9 * (3 * 0.07**2 + 0.1**2) / 12)
    assert p.restitution == 1.0
    assert p.soil_unloading_stiffness_N_per_m == p.leg.ground_stiffness_N_per_m
    plastic = p.replace(soil_model="plastic")
    assert plastic.restitution == 0.5
    assert plastic.soil_unloading_stiffness_N_per_m == pytest.approx(4.0 * 4000.0)
    # the static tipping limits of docs/planar_model.md §2: atan(rho/H), atan(rho/(2H))
    leg = p.leg
    rho = p.hinge_radius_m + leg.leg_length_m * math.cos(leg.rest_angle_rad)
    depth = -leg.leg_length_m * math.sin(leg.rest_angle_rad)
    height = (0.9 * (depth + 0.05) + 3 * 0.02 * (depth - leg.leg_com_distance_m
                                                 * math.sin(-leg.rest_angle_rad))) / 0.96
    assert math.tan(p.static_tipping_slope_rad("leg1")) == pytest.approx(rho / height)
    assert math.tan(p.static_tipping_slope_rad("legs23")) == pytest.approx(rho / (2 * height))
    assert math.degrees(p.static_tipping_slope_rad("leg1")) == pytest.approx(38.0, abs=0.05)
    assert math.degrees(p.static_tipping_slope_rad("legs23")) == pytest.approx(21.3, abs=0.05)


def test_variations_and_flat_construction():
    p = PlanarLanderParams().with_leg(spring_model="linear", ground_friction=0.3)
    assert p.leg.spring_model == "linear" and p.leg.ground_friction == 0.3
    q = PlanarLanderParams.from_flat(slope_deg=5.0, ground_friction=0.3, spring_model="linear")
    assert q == p.replace(slope_deg=5.0)
    with pytest.raises(ValueError, match="unknown parameter"):
        PlanarLanderParams.from_flat(slop_deg=5.0)
    with pytest.raises(ValueError, match="unknown planar parameter"):
        p.replace(ground_friction=0.3)
    d = p.to_dict()
    assert d["leg"]["spring_model"] == "linear" and d["slope_deg"] == 0.0


NUMERIC = [f.name for f in fields(PlanarLanderParams)
           if f.name not in ("leg", "soil_model", "soil_restitution", "chassis_pitch_inertia_kgm2")]


@pytest.mark.parametrize("name", NUMERIC)
@pytest.mark.parametrize("bad", [-1e3, math.nan, math.inf])
def test_invalid_values_name_the_field_its_value_and_range(name, bad):
    with pytest.raises(ValueError, match=name) as info:
        PlanarLanderParams(**{name: bad})
    message = str(info.value)
    assert "\n" not in message and ("range" in message or "valid" in message)


@pytest.mark.parametrize("changes, field", [
    ({"soil_model": "mud"}, "soil_model"),
    ({"soil_restitution": 0.5}, "soil_restitution"),  # the paper's ground has no restitution
    ({"soil_model": "plastic", "soil_restitution": 0.0}, "soil_restitution"),
    ({"soil_model": "plastic", "soil_restitution": 1.5}, "soil_restitution"),
    ({"chassis_top_m": -0.01}, "chassis_top_m"),
    ({"chassis_bottom_m": -0.2}, "chassis_bottom_m"),  # below the feet at full stroke
    ({"leg_axial_inertia_kgm2": 1.0}, "leg_axial_inertia_kgm2"),
    ({"chassis_pitch_inertia_kgm2": 0.0}, "chassis_pitch_inertia_kgm2"),
    ({"slope_deg": 60.0}, "slope_deg"),
    ({"touchdown_pitch_deg": -45.0}, "touchdown_pitch_deg"),
    ({"leg": {"spring_model": "vrd"}}, "leg"),
])
def test_inconsistent_values_are_rejected(changes, field):
    with pytest.raises(ValueError, match=field):
        PlanarLanderParams(**changes)


def test_a_lander_that_cannot_land_is_a_clear_error():
    # moving downhill faster than it falls, its lowest foot never approaches the ground
    p = PlanarLanderParams(slope_deg=30.0, touchdown_horizontal_velocity_m_s=8.0)
    with pytest.raises(ValueError, match="touchdown_horizontal_velocity_m_s"):
        simulate_planar_landing(p, duration_s=0.01, record_every=None)


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    spring=st.sampled_from(SPRING_MODELS),
    soil=st.sampled_from(SOIL_MODELS),
    slope=st.floats(-25.0, 25.0),
    vx=st.floats(-1.0, 1.0),
    pitch=st.floats(-10.0, 10.0),
    rate=st.floats(-30.0, 30.0),
    mu=st.floats(0.0, 0.8),
    height=st.floats(0.05, 0.8),
    leg_mass=st.floats(0.002, 0.08),
    hinge_radius=st.floats(0.02, 0.15),
    com=st.floats(-0.02, 0.12),
    ratchet=st.booleans(),
)
def test_every_accepted_draw_finishes_with_finite_metrics(spring, soil, slope, vx, pitch, rate,
                                                          mu, height, leg_mass, hinge_radius,
                                                          com, ratchet):
    try:
        p = PlanarLanderParams(slope_deg=slope, touchdown_horizontal_velocity_m_s=vx,
                               touchdown_pitch_deg=pitch, touchdown_pitch_rate_deg_s=rate,
                               soil_model=soil, hinge_radius_m=hinge_radius,
                               chassis_com_height_m=com).with_leg(
            spring_model=spring, ground_friction=mu, drop_height_m=height, leg_mass_kg=leg_mass)
        result = simulate_planar_landing(p, duration_s=0.15, record_every=None, ratchet=ratchet)
    except ValueError as exc:  # a rejected draw must say which parameter and why, in one line
        assert "\n" not in str(exc) and "valid" in str(exc)
        return
    m = result.metrics
    always = [n for n in METRIC_NAMES if n not in BOOL_METRICS and "_time" not in n
              and n not in ("theoretical_best", "eta_E_eff", "eps_peak_vs_theoretical",
                            "eps_eta_vs_theoretical", "inversion_time", "deceleration_time")]
    for name in always:
        assert np.isfinite(getattr(m, name)), name
    assert m.energy_balance_error < 2e-3 * m.energy_initial + 1e-9
