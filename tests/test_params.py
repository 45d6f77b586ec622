"""The parameter object: Table 2 defaults, derived values, validation."""

import math
from dataclasses import fields

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from vrd_gym.params import GRAVITY_PRESETS, LanderParams, ParamsCache, resolve_gravity
from vrd_gym.physics.model import stiffest_vibration
from vrd_gym.simulation import DEFAULT_SIM_DT, MAX_OMEGA_DT, simulate_drop


def test_table2_defaults_and_derived_values():
    p = LanderParams()
    assert p.spring_max_force_N == 220.0 and p.spring_stiffness_N_per_m == 14_700.0
    assert p.chassis_mass_per_leg_kg == pytest.approx(0.3)
    # NOTES: Eq 5 with phi = -20 deg, s = 0.2527 m, Y_d = 0.13 m gives Delta beta ~ 38.9 deg
    assert math.degrees(p.stroke_angle_rad) == pytest.approx(38.92, abs=0.01)
    assert math.degrees(p.rest_angle_rad) == pytest.approx(-58.92, abs=0.01)
    # the hinge height above the foot changes by exactly Y_d over the stroke
    assert p.available_stroke_m == pytest.approx(p.stroke_m, rel=1e-12)
    # Table 1: touchdown at sqrt(2 g H) = 3.13 m/s
    assert p.touchdown_speed_m_s == pytest.approx(3.1321, abs=1e-4)
    # Table 2: F_y = E_d / Y_d with E_d = (m/3) g H = 1.4715 J
    assert p.design_foot_force_N * p.stroke_m == pytest.approx(1.4715, rel=1e-12)
    assert p.best_possible_deceleration_m_s2 == pytest.approx(9.81 * 0.5 / 0.13)


def test_touchdown_velocity_overrides_drop_height():
    p = LanderParams(touchdown_velocity_m_s=2.0)
    assert p.touchdown_speed_m_s == 2.0
    assert p.effective_drop_height_m == pytest.approx(4.0 / (2 * 9.81))


NUMERIC = [
    f.name
    for f in fields(LanderParams)
    if f.name not in ("spring_model", "damped", "spring_preload_Nm", "spring_rate_Nm_per_rad")
]


@pytest.mark.parametrize("name", NUMERIC)
@pytest.mark.parametrize("bad", [-1.0, math.nan, math.inf])
def test_invalid_values_name_the_parameter(name, bad):
    if bad == -1.0 and name in ("end_angle_deg", "u_deg"):
        bad = -95.0
    with pytest.raises(ValueError, match=name):
        LanderParams(**{name: bad})


def test_eq5_without_solution_names_stroke():
    with pytest.raises(ValueError, match="stroke_m.*Eq 5"):
        LanderParams(stroke_m=0.3)


def test_leg_above_horizontal_is_rejected():
    with pytest.raises(ValueError, match="end_angle_deg"):
        LanderParams(end_angle_deg=10.0)


def test_spring_arguments_validated():
    with pytest.raises(ValueError, match="spring_model"):
        LanderParams(spring_model="coil")
    with pytest.raises(ValueError, match="spring_preload_Nm"):
        LanderParams(spring_model="vrd", spring_preload_Nm=1.0)
    with pytest.raises(ValueError, match="spring_preload_Nm"):
        LanderParams(spring_model="linear", spring_preload_Nm=1.0)
    with pytest.raises(ValueError, match="damped"):
        LanderParams(damped=1)
    assert LanderParams(spring_model="linear").spring_torque_parameters() == (0.0, 6.59)
    assert LanderParams(spring_model="preloaded").spring_torque_parameters() == (1.0, 3.64)


def test_replace_validates_and_rejects_unknown_names():
    p = LanderParams().replace(gravity_m_s2=3.721)
    assert p.gravity_m_s2 == 3.721
    with pytest.raises(ValueError, match="unknown parameter"):
        LanderParams().replace(gravity=1.0)
    with pytest.raises(ValueError, match="leg_mass_kg"):
        LanderParams().replace(leg_mass_kg=0.0)


def test_gravity_presets():
    for name in ("earth", "mars", "moon", "titan", "ceres"):
        assert resolve_gravity(name) == GRAVITY_PRESETS[name] > 0
    assert resolve_gravity("MARS") == GRAVITY_PRESETS["mars"]
    assert resolve_gravity("3.5") == 3.5
    with pytest.raises(ValueError, match="gravity"):
        resolve_gravity("pluto")


# --- property-based: inside the ranges a drop finishes with finite metrics; outside, ValueError
_INSIDE = {
    "lander_mass_kg": st.floats(0.3, 3.0),
    "leg_mass_kg": st.floats(1e-3, 0.1),
    "leg_mass_position": st.floats(0.1, 1.0),
    "gravity_m_s2": st.floats(0.2, 15.0),
    "drop_height_m": st.floats(0.0, 1.0),
    "ground_stiffness_N_per_m": st.floats(1000.0, 10000.0),
    "ground_damping_Ns_per_m": st.floats(0.0, 5.0),
    "ground_friction": st.floats(0.0, 0.8),
    "hinge_damping_Nms_per_rad": st.floats(0.0, 0.2),
    "spring_model": st.sampled_from(["vrd", "vrd-eq27", "linear", "preloaded",
                                     "preloaded-zero-stiffness"]),
    "damped": st.booleans(),
}


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.fixed_dictionaries(_INSIDE))
def test_property_inside_ranges_drop_is_finite(values):
    p = LanderParams(**values)
    # the default step, or the one that resolves a light leg (a coarser one is refused)
    dt = min(DEFAULT_SIM_DT, MAX_OMEGA_DT / stiffest_vibration(p)[0])
    m = simulate_drop(p, sim_dt=dt, duration_s=0.3, record_every=None).metrics
    for name, value in m.to_dict().items():
        if isinstance(value, float) and name not in (
            "inversion_time", "deceleration_time", "bottom_out_time", "theoretical_best",
            "eta_E_eff", "eps_peak_vs_theoretical", "eps_eta_vs_theoretical", "peak_over_best",
        ):
            assert math.isfinite(value), (name, value)
    assert m.energy_balance_error < 1e-2 * max(m.energy_initial, 1e-3)


_OUTSIDE = st.sampled_from(
    [
        ("lander_mass_kg", st.floats(-10.0, 0.0)),
        ("leg_mass_kg", st.floats(-1.0, 0.0)),
        ("leg_mass_position", st.floats(1.0001, 5.0)),
        ("gravity_m_s2", st.floats(-20.0, 0.0)),
        ("drop_height_m", st.floats(-5.0, -1e-9)),
        ("ground_stiffness_N_per_m", st.floats(-1e4, 0.0)),
        ("ground_friction", st.floats(-2.0, -1e-9)),
        ("stroke_m", st.floats(0.25, 1.0)),
        ("friction_velocity_tolerance_m_s", st.floats(-1.0, 0.0)),
    ]
)


@settings(max_examples=40, deadline=None)
@given(_OUTSIDE.flatmap(lambda pair: st.tuples(st.just(pair[0]), pair[1])))
def test_property_outside_ranges_raise_naming_the_parameter(pair):
    name, value = pair
    with pytest.raises(ValueError, match=name):
        LanderParams(**{name: value})


def test_params_cache_is_keyed_on_the_object_and_bounded():
    calls = []
    cache = ParamsCache(lambda p: calls.append(p) or p.drop_height_m, size=2)
    a, b, c = LanderParams(), LanderParams(), LanderParams(drop_height_m=0.5)
    assert cache(a) == cache(a) == a.drop_height_m and len(calls) == 1
    cache(b)  # equal but another object: computed again
    assert len(calls) == 2
    cache(c)  # a third entry empties the full cache first
    cache(a)
    assert len(calls) == 4 and cache(c) == 0.5 and len(calls) == 4
