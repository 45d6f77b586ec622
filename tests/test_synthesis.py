"""VRD synthesis (Sec 3.1, Eqs 5, 7-17)."""

import math

import numpy as np
import pytest

from vrd_gym.params import LanderParams
from vrd_gym.physics.synthesis import synthesize


@pytest.fixture(scope="module")
def design():
    return synthesize(LanderParams())


def test_spring_energy_equals_foot_force_times_stroke(design):
    # the spring stores exactly the work of the constant foot force over the stroke
    assert design.spring_energy_J == pytest.approx(design.target_energy_J, rel=1e-6)
    assert design.target_energy_J == pytest.approx(1.4715, rel=1e-9)


def test_table2_eta_E(design):
    # Table 2: eta_E = 44.692 %
    assert design.eta_E == pytest.approx(0.44692, abs=5e-6)


def test_eq14_interpolation_matches_the_solver_event(design):
    assert design.delta_alpha_rad == pytest.approx(design.delta_alpha_event_rad, rel=1e-7)
    assert design.preload_force_N == pytest.approx(
        220.0 - 14_700.0 * 0.0032 * design.delta_alpha_rad, rel=1e-12
    )  # Eq 9


def test_drum_delivers_a_constant_foot_force(design):
    f = design.quasi_static_foot_force_N
    assert np.allclose(f, design.foot_force_N, rtol=1e-6)
    assert design.eta_E_eff_quasi_static > 0.99999
    # the torque it needs grows with the lever arm s cos(theta): about 1.8x over the stroke
    ratio = design.torque_Nm[-1] / design.torque_Nm[0]
    expected = math.cos(design.end_angle_rad) / math.cos(design.rest_angle_rad)
    assert ratio == pytest.approx(expected, rel=1e-4)
    assert 1.7 < ratio < 1.9


def test_feasibility_report(design):
    rep = design.feasibility_report()
    assert rep["feasible"] and rep["profile_is_real"] and rep["profile_is_regular"]
    assert rep["min_centre_distance_margin_m"] > 0
    assert np.all(np.abs(design.dg_dalpha) < 0.02)  # dg/dalpha below C_d = w
    assert design.profile.shape == (design.alpha.size, 2)
    closed = design.profile_at(design.delta_alpha_rad)
    assert closed.shape == design.profile.shape
    # rotation preserves the distances to the drum axis
    assert np.allclose(np.hypot(*closed.T), np.hypot(*design.profile.T))


def test_beta_is_monotonic_and_reaches_the_stroke(design):
    assert np.all(np.diff(design.beta) > 0)
    assert design.beta[-1] <= design.stroke_angle_rad < design.beta[-1] + 1e-2


def test_too_weak_spring_names_the_parameter():
    with pytest.raises(ValueError, match="spring_max_force_N"):
        synthesize(LanderParams(spring_max_force_N=150.0))


def test_narrow_centre_distance_is_reported_infeasible():
    d = synthesize(LanderParams(drum_centre_distance_m=0.01))
    assert not d.profile_is_real and not d.feasible


def test_eq27_fit_is_close_to_the_drum(design):
    phi = design.phi_grid
    approx = design.eq27_preload_Nm + design.eq27_rate_Nm_per_rad * phi
    assert np.max(np.abs(approx - design.torque_Nm)) < 0.1 * design.torque_Nm.max()
