"""The planar kernel against its scipy reference, its energy ledger, the exact touchdown, and the
mechanics with exact answers: free fall, rest and sliding on an incline, the static tipping
limit."""

import math

import numpy as np
import pytest

from vrd_gym.params import SPRING_MODELS
from vrd_gym.params_planar import PlanarLanderParams
from vrd_gym.physics import planar_kernel as PK
from vrd_gym.physics.planar_model import touchdown
from vrd_gym.physics.planar_reference import reference_landing
from vrd_gym.simulation import SimulationError
from vrd_gym.simulation_planar import (
    DEFAULT_PLANAR_SIM_DT,
    PlanarLanderBatch,
    simulate_planar_landing,
)

REF_SAMPLE_S = 5e-6


def _traj(run, ref):
    """Largest trajectory differences: positions over their range, angles over the largest
    angle range of the landing (pitch and both deflections)."""
    idx = np.round(run.time / REF_SAMPLE_S).astype(int)
    ok = idx < ref.time.size
    s, r = run.states[ok], ref.states[idx[ok]]
    pos = max(np.ptp(r[:, PK.STATE.X]), np.ptp(r[:, PK.STATE.Y]))
    ang = max(np.ptp(r[:, c]) for c in (PK.STATE.PITCH, PK.STATE.PHI1, PK.STATE.PHI23))
    return (max(np.abs(s[:, c] - r[:, c]).max() for c in (PK.STATE.X, PK.STATE.Y)) / pos,
            max(np.abs(s[:, c] - r[:, c]).max()
                for c in (PK.STATE.PITCH, PK.STATE.PHI1, PK.STATE.PHI23)) / ang)


GRID = [
    # (spring, slope, horizontal velocity, pitch, pitch rate, friction, soil)
    ("vrd", 10.0, 0.5, 3.0, 10.0, 0.3, "paper"),
    ("vrd-eq27", -10.0, -0.5, -3.0, 10.0, 0.3, "paper"),
    ("linear", 15.0, -0.5, 5.0, 0.0, 0.6, "paper"),
    ("preloaded", -5.0, 0.3, 0.0, -20.0, 0.0, "paper"),
    ("preloaded-zero-stiffness", 0.0, 0.8, -5.0, 0.0, 0.3, "paper"),
    ("vrd", 5.0, 0.0, 0.0, 0.0, 0.3, "plastic"),
]


@pytest.mark.parametrize("case", GRID, ids=lambda c: f"{c[0]}-a{c[1]:g}-v{c[2]:g}-p{c[3]:g}")
def test_kernel_matches_the_scipy_reference(case):
    spring, slope, vx, pitch, rate, mu, soil = case
    params = PlanarLanderParams(slope_deg=slope, touchdown_horizontal_velocity_m_s=vx,
                                touchdown_pitch_deg=pitch, touchdown_pitch_rate_deg_s=rate,
                                soil_model=soil).with_leg(spring_model=spring, ground_friction=mu,
                                                          drop_height_m=0.3)
    duration = 0.12  # the deceleration phase: touchdown, the stroke, the inversion point
    ref = reference_landing(params, duration_s=duration, sample_dt=REF_SAMPLE_S)
    assert ref.metrics.energy_balance_error < 1e-6 * ref.metrics.energy_initial
    at_default = simulate_planar_landing(params, duration_s=duration, record_every=1)
    m, r = at_default.metrics, ref.metrics
    assert m.peak_deceleration == pytest.approx(r.peak_deceleration, rel=2e-3)
    for name in ("Y_d", "E_d", "deceleration_time"):
        # (the deceleration time is nan in both where the payload has not turned by the end)
        assert getattr(m, name) == pytest.approx(getattr(r, name), rel=3e-3, nan_ok=True), name
    assert m.tipped_over == r.tipped_over and m.bottomed_out == r.bottomed_out
    # trajectories to 1e-3 at a fifth of the default step (the scheme is first order at impacts)
    fine = simulate_planar_landing(params, duration_s=duration, sim_dt=5e-6, record_every=1)
    pos, ang = _traj(fine, ref)
    assert pos < 1e-3 and ang < 1e-3, (pos, ang)
    assert fine.metrics.peak_deceleration == pytest.approx(r.peak_deceleration, rel=5e-4)


@pytest.mark.parametrize("changes, ratchet", [
    ({}, False),
    ({"leg": {"damped": False}}, False),
    ({"slope_deg": 10.0, "touchdown_pitch_deg": 3.0, "leg": {"ground_friction": 0.3}}, False),
    ({"slope_deg": -8.0, "soil_model": "plastic", "leg": {"ground_friction": 0.6}}, False),
    ({"slope_deg": 5.0, "leg": {"ground_friction": 0.3}}, True),
], ids=["flat", "undamped", "slope-friction", "plastic", "ratchets"])
def test_energy_balance_at_the_default_step_and_falling_with_it(changes, ratchet):
    leg = {"drop_height_m": 0.3, **changes.pop("leg", {})}
    params = PlanarLanderParams(**changes).with_leg(**leg)
    errors = []
    for dt in (DEFAULT_PLANAR_SIM_DT, DEFAULT_PLANAR_SIM_DT / 4):
        m = simulate_planar_landing(params, sim_dt=dt, duration_s=0.5, record_every=None,
                                    ratchet=ratchet).metrics
        errors.append(m.energy_balance_error / m.energy_initial)
    assert errors[0] < 2e-3
    # falling with the step, from the default down (first order: a quarter of the step gives a
    # quarter of the error; coarser steps can cancel errors by chance)
    assert errors[1] < errors[0] / 2.0, errors
    if params.soil_model == "plastic":
        assert m.dissipated_soil > 0.0
    if ratchet:
        assert m.dissipated_ratchet > -1e-4 * m.energy_initial


def test_ratchets_hold_the_legs_they_are_engaged_on():
    params = PlanarLanderParams().with_leg(drop_height_m=0.3)
    free = simulate_planar_landing(params, duration_s=0.6, record_every=None).metrics
    both = simulate_planar_landing(params, duration_s=0.6, record_every=None,
                                   ratchet=True).metrics
    assert both.rebound_height < 0.05 * free.rebound_height
    batch = PlanarLanderBatch([params])
    held = np.array([[True, False]])
    damping = np.full((1, 2), params.leg.effective_hinge_damping)
    max1 = 0.0
    for _ in range(400):
        batch.step(damping, held, 25)
        max1 = max(max1, batch.state[0, PK.STATE.PHI1])
        assert batch.state[0, PK.STATE.PHI1] >= max1 - 1e-12  # leg 1 never turns back
        assert batch.state[0, PK.STATE.VPHI1] >= 0.0


def test_no_adhesion_with_a_stiff_ground_damper():
    """A ground damper far stiffer than a foot's inertia over one step can pull only in the one
    step a foot leaves the ground (the contact is decided at the step's start, as in the first
    core), never two steps running: no foot stays held to the ground (docs §6)."""
    params = PlanarLanderParams(slope_deg=-15.0).with_leg(drop_height_m=0.1,
                                                         ground_damping_Ns_per_m=300.0)
    batch = PlanarLanderBatch([params])
    damping = np.full((1, 2), 0.01)
    last = np.zeros(2, bool)
    pulled = pushed = 0.0
    for _ in range(4000):
        batch.step(damping, np.zeros((1, 2), bool), 1)
        forces = batch.acc[0, [PK.ACC.FN1, PK.ACC.FN23]]
        now = forces < 0.0
        assert not np.any(now & last)
        last = now
        pulled += -forces[now].sum()
        pushed += forces[~now].sum()
    assert pulled < 0.02 * pushed


def test_touchdown_is_the_first_contact_of_the_ballistic_fall():
    level = touchdown(PlanarLanderParams())
    leg = PlanarLanderParams().leg
    assert level.state[PK.STATE.Y] == -leg.leg_length_m * math.sin(leg.rest_angle_rad)
    assert level.state[PK.STATE.VY] == -leg.touchdown_speed_m_s and level.first_contact == "all"
    assert level.time_from_release_s == pytest.approx(leg.touchdown_time_s, rel=1e-15)
    # pitched up 8 deg (leg 1 high): legs 2-3 hang lower than a level lander's and touch first,
    # before the nominal instant; on a slope falling towards leg 1, pitched down, the uphill legs
    # 2-3 are lifted and the contact comes after it
    later = touchdown(PlanarLanderParams(slope_deg=10.0, touchdown_pitch_deg=-2.0))
    assert later.before_nominal_s < 0.0 and later.first_contact == "legs23"
    p = PlanarLanderParams(touchdown_pitch_deg=8.0, touchdown_pitch_rate_deg_s=-100.0)
    td = touchdown(p)
    assert td.before_nominal_s > 0.0 and td.first_contact == "legs23"
    assert td.state[PK.STATE.PITCH] == pytest.approx(
        p.pitch_rad - p.pitch_rate_rad_s * td.before_nominal_s, rel=1e-12)
    batch = PlanarLanderBatch([p])
    obs = np.empty((1, 8))
    PK.geometry_batch(td.state[None, :], batch.param_rows[:1], obs)
    assert min(obs[0, 3], obs[0, 4]) == pytest.approx(0.0, abs=1e-12)
    # before it, on the fall that led there, no foot was at or below the ground
    g = p.leg.gravity_m_s2
    for back in np.linspace(1e-4, 0.05, 40):
        st = td.state.copy()
        st[PK.STATE.PITCH] -= p.pitch_rate_rad_s * back
        # the CoM's parabola backwards, O following the turned body (touchdown's own geometry)
        com_h = (p.chassis_mass_kg * p.chassis_com_height_m + 3 * p.leg.leg_mass_kg
                 * p.leg.leg_com_distance_m * math.sin(p.leg.rest_angle_rad)) / p.total_mass_kg

        def com(s, com_h=com_h):
            return np.array([s[PK.STATE.X] - com_h * math.sin(s[PK.STATE.PITCH]),
                             s[PK.STATE.Y] + com_h * math.cos(s[PK.STATE.PITCH])])

        c0 = com(td.state)
        vc = np.array([p.touchdown_horizontal_velocity_m_s, td.state[PK.STATE.VY]
                       - p.pitch_rate_rad_s * com_h * math.sin(td.state[PK.STATE.PITCH])])
        c = c0 - vc * back - np.array([0.0, 0.5 * g * back * back])
        st[PK.STATE.X] = c[0] + com_h * math.sin(st[PK.STATE.PITCH])
        st[PK.STATE.Y] = c[1] - com_h * math.cos(st[PK.STATE.PITCH])
        PK.geometry_batch(st[None, :], batch.param_rows[:1], obs)
        assert min(obs[0, 3], obs[0, 4]) > 0.0


def test_analytic_free_fall():
    p = PlanarLanderParams(slope_deg=-6.0, touchdown_horizontal_velocity_m_s=0.4).with_leg(
        drop_height_m=0.37, gravity_m_s2=3.721)
    m = simulate_planar_landing(p, duration_s=0.02, record_every=None).metrics
    assert m.touchdown_time == pytest.approx(math.sqrt(2 * 0.37 / 3.721), rel=1e-12)
    assert m.touchdown_vertical_velocity == pytest.approx(math.sqrt(2 * 3.721 * 0.37), rel=1e-12)
    assert m.touchdown_horizontal_velocity == pytest.approx(0.4, rel=1e-12)
    a = math.radians(-6.0)
    normal = m.touchdown_vertical_velocity * math.cos(a) - 0.4 * math.sin(a)
    assert m.touchdown_velocity == pytest.approx(normal, rel=1e-12)


def _on_incline(slope_deg, mu, duration_s, stiff=False):
    """The lander put down at rest on an incline, aligned with it, on a well damped ground."""
    leg = dict(drop_height_m=0.0, ground_friction=mu, ground_damping_Ns_per_m=40.0)
    dt = DEFAULT_PLANAR_SIM_DT
    if stiff:
        leg["ground_stiffness_N_per_m"] = 2e5
        dt = 1e-5  # the contact of a foot on a 2e5 N/m ground wants the smaller step (docs §6)
    p = PlanarLanderParams(slope_deg=slope_deg, touchdown_pitch_deg=-slope_deg).with_leg(**leg)
    return p, simulate_planar_landing(p, duration_s=duration_s, sim_dt=dt,
                                      record_every=int(round(0.01 / dt)))


def _along_slope(result, slope_deg):
    a = math.radians(slope_deg)
    s = result.states
    return s[:, PK.STATE.X] * math.cos(a) - s[:, PK.STATE.Y] * math.sin(a)


@pytest.mark.parametrize("slope_deg", [8.0, -12.0])
def test_incline_below_the_friction_limit_the_lander_creeps_at_the_regularised_rate(slope_deg):
    mu = 1.2 * math.tan(math.radians(abs(slope_deg)))
    p, r = _on_incline(slope_deg, mu, 1.5)
    late = r.time > 0.8
    speed = np.polyfit(r.time[late], _along_slope(r, slope_deg)[late], 1)[0]
    creep = p.leg.friction_velocity_tolerance_m_s * math.tan(math.radians(slope_deg)) / mu
    assert speed == pytest.approx(creep, rel=0.02)
    assert not r.metrics.tipped_over


@pytest.mark.parametrize("slope_deg, mu", [(15.0, 0.0), (15.0, 0.2), (-12.0, 0.15)])
def test_incline_above_the_friction_limit_the_lander_slides(slope_deg, mu):
    p, r = _on_incline(slope_deg, mu, 1.5)
    late = r.time > 0.6
    accel = 2.0 * np.polyfit(r.time[late], _along_slope(r, slope_deg)[late], 2)[0]
    a = math.radians(slope_deg)
    expected = 9.81 * (math.sin(a) - math.copysign(mu * math.cos(a), a))
    assert accel == pytest.approx(expected, rel=0.01)


@pytest.mark.parametrize("downhill", ["legs23", "leg1"])
def test_static_tipping_limit_from_the_support_geometry(downhill):
    crit = math.degrees(PlanarLanderParams().static_tipping_slope_rad(downhill))
    sign = -1.0 if downhill == "legs23" else 1.0
    for delta, tips in ((-0.5, False), (0.5, True)):
        _, r = _on_incline(sign * (crit + delta), 0.9, 0.4, stiff=True)
        assert r.metrics.tipped_over == tips, (downhill, delta)
        assert (r.margin[0] > 0.0) != tips  # the margin's sign at rest is the static criterion


def test_a_non_finite_state_raises_a_clear_error():
    p = PlanarLanderParams().with_leg(ground_stiffness_N_per_m=1e12)
    with pytest.raises(SimulationError, match="non-finite"):
        simulate_planar_landing(p, sim_dt=1e-3, record_every=None)


def test_bad_arguments():
    with pytest.raises(ValueError, match="sim_dt"):
        simulate_planar_landing(sim_dt=0.0)
    with pytest.raises(ValueError, match="duration_s"):
        simulate_planar_landing(duration_s=-1.0)
    with pytest.raises(ValueError, match="record_every"):
        simulate_planar_landing(record_every=0)
    with pytest.raises(ValueError, match="damping"):
        simulate_planar_landing(damping=-0.1)


@pytest.mark.slow
@pytest.mark.parametrize("spring", SPRING_MODELS)
def test_kernel_matches_the_reference_on_a_bigger_grid(spring):
    """60 landings with friction on slopes both ways, sideways velocity and pitch both ways: the
    feet of legs 2-3 stick and slip in 2D, which the friction's Newton iterations resolve
    (docs §6; the linearisation alone missed the bound on 5 of them by up to 17 times)."""
    for slope in (-15.0, 0.0, 15.0):
        for vx in (-0.6, 0.6):
            for pitch in (-6.0, 6.0):
                test_kernel_matches_the_scipy_reference(
                    (spring, slope, vx, pitch, 15.0, 0.3, "paper"))
