"""The compiled integrator: against scipy, energy, convergence, batching and hand-derived limits."""

import math

import numba
import numpy as np
import pytest

from vrd_gym.params import SPRING_MODELS, LanderParams
from vrd_gym.physics import kernel as K
from vrd_gym.physics import laws
from vrd_gym.physics.reference import reference_drop
from vrd_gym.simulation import DEFAULT_SIM_DT, LanderBatch, SimulationError, simulate_drop

METRICS = ("peak_deceleration", "Y_d", "E_d", "rebound_height")


def _rel(a, b):
    return abs(a - b) / abs(b)


@pytest.mark.parametrize(
    "changes",
    [{"spring_model": m} for m in SPRING_MODELS]
    + [{"damped": False}, {"ground_friction": 0.3}, {"drop_height_m": 0.3}],
    ids=lambda c: "-".join(f"{k}={v}" for k, v in c.items()),
)
def test_kernel_matches_scipy_reference(changes):
    params = LanderParams(**changes)
    ref = reference_drop(params, rtol=1e-10).metrics
    got = simulate_drop(params, record_every=None).metrics
    for name in METRICS:
        assert _rel(getattr(got, name), getattr(ref, name)) < 5e-3, name
    assert got.bottomed_out == ref.bottomed_out


@pytest.mark.parametrize(
    "changes",
    [{}, {"damped": False}, {"ground_friction": 0.3},
     {"damped": False, "ground_damping_Ns_per_m": 0.0, "end_stop_damping_Nms_per_rad": 0.0}],
    ids=["damped", "undamped-hinge", "friction", "all-undamped"],
)
def test_energy_balance(changes):
    params = LanderParams(**changes)
    ref = reference_drop(params, rtol=1e-12, atol=1e-14).metrics
    assert ref.energy_balance_error < 1e-8 * ref.energy_initial
    got = simulate_drop(params, record_every=None).metrics
    assert got.energy_balance_error < 1e-3 * got.energy_initial
    # something was dissipated where dampers exist, nothing where none do
    total = got.dissipated_hinge + got.dissipated_ground + got.dissipated_friction
    if params.damped:
        assert got.dissipated_hinge > 0
    if params.ground_friction > 0:
        assert got.dissipated_friction > 0
    assert total >= 0


def test_energy_balance_with_ratchet():
    got = simulate_drop(LanderParams(), ratchet=True, record_every=None).metrics
    assert got.energy_balance_error < 1e-3 * got.energy_initial
    # the constraint impulse absorbs the backward motion (up to the scheme's O(dt) slack)
    assert got.dissipated_ratchet > -1e-4 * got.energy_initial


def test_energy_error_falls_with_the_step():
    params = LanderParams(drop_height_m=0.3, damped=False)
    errors = [
        simulate_drop(params, sim_dt=dt, record_every=None).metrics.energy_balance_error
        for dt in (2e-4, 1e-4, 5e-5)
    ]
    # at least first order: each halving removes a good part of the error
    assert errors[1] < errors[0] / 1.7 and errors[2] < errors[1] / 1.7, errors


@pytest.mark.parametrize("spring", SPRING_MODELS)
@pytest.mark.parametrize("damped", [True, False])
def test_halving_the_step_changes_peak_and_yd_little(spring, damped):
    params = LanderParams(spring_model=spring, damped=damped)
    a = simulate_drop(params, sim_dt=DEFAULT_SIM_DT, record_every=None).metrics
    b = simulate_drop(params, sim_dt=DEFAULT_SIM_DT / 2, record_every=None).metrics
    assert _rel(a.peak_deceleration, b.peak_deceleration) < 2e-3
    assert _rel(a.Y_d, b.Y_d) < 2e-3


def test_single_and_batched_paths_are_identical():
    params = [
        LanderParams(spring_model=m, damped=d, gravity_m_s2=g)
        for m in SPRING_MODELS
        for d in (True, False)
        for g in (9.81, 3.721, 1.62, 1.352, 0.28, 5.0, 11.77)
    ]
    assert len(params) > K.PARALLEL_THRESHOLD  # exercises the multi-threaded loop
    assert len(params) % K.BLOCK != 0  # and a partly filled SIMD block
    batch = LanderBatch(params)
    damping = np.array([p.effective_hinge_damping for p in params])
    ratchet = np.arange(len(params)) % 3 == 0
    for _ in range(40):
        batch.step(damping, ratchet, 20)
    for i, p in enumerate(params):
        one = LanderBatch([p])
        for _ in range(40):
            one.step(damping[i : i + 1], ratchet[i : i + 1], 20)
        assert np.array_equal(one.state[0], batch.state[i])
        assert np.array_equal(one.acc[0], batch.acc[i], equal_nan=True)


def test_branch_free_atan_and_cos_sin_match_libm():
    @numba.njit
    def evaluate(x, out):
        for i in range(x.size):
            out[0, i] = laws.atan(x[i])
            out[1, i], out[2, i] = laws.cos_sin(x[i])

    rng = np.random.default_rng(0)
    x = np.concatenate([
        rng.standard_normal(200_000) * 10.0 ** rng.uniform(-8, 6, 200_000),
        np.linspace(-7.0, 7.0, 100_001),
        [0.0, 0.66, laws._T3P8, math.pi / 4, math.pi / 2, math.pi, 1e6],
    ])
    out = np.empty((3, x.size))
    evaluate(x, out)
    atan_ulp = np.abs(out[0] - np.arctan(x)) / np.spacing(np.abs(np.arctan(x)) + 1e-300)
    assert atan_ulp.max() <= 1.0
    assert np.arctan(np.inf) == laws.atan(np.inf) and math.isnan(laws.atan(np.nan))
    small = np.abs(x) < 1e3  # the angles the kernel sees are a few radians
    for got, ref in ((out[1], np.cos(x)), (out[2], np.sin(x))):
        assert np.max(np.abs(got - ref)[small]) <= np.spacing(1.0)
        assert np.max(np.abs(got - ref)) <= 1e-9


def test_run_block_steps_only_active_landers_and_checks_its_width():
    params = [LanderParams(), LanderParams(spring_model="linear"), LanderParams(damped=False)]
    batch = LanderBatch(params)
    state0, acc0 = batch.state.copy(), batch.acc.copy()
    args = (batch.param_rows, batch.tables.array, np.full(3, 0.01), np.zeros(3, bool))
    active = np.array([True, False, True])
    K.run_block(0, 3, batch.state, batch.acc, *args, active, 50, batch.sim_dt)
    assert np.array_equal(batch.state[1], state0[1])
    assert np.array_equal(batch.acc[1], acc0[1], equal_nan=True)
    assert not np.array_equal(batch.state[0], state0[0])
    # the same two landers stepped on their own give the same numbers
    alone = LanderBatch([params[2]])
    K.run_block(0, 1, alone.state, alone.acc, alone.param_rows, alone.tables.array,
                np.full(1, 0.01), np.zeros(1, bool), K._EVERY, 50, alone.sim_dt)
    assert np.array_equal(alone.state[0], batch.state[2])
    with pytest.raises(ValueError, match="BLOCK"):
        big = LanderBatch([LanderParams()] * (K.BLOCK + 1))
        K.run_block(0, K.BLOCK + 1, big.state, big.acc, big.param_rows, big.tables.array,
                    np.zeros(K.BLOCK + 1), np.zeros(K.BLOCK + 1, bool), K._EVERY, 1, big.sim_dt)


def test_simulate_drop_recorded_and_unrecorded_agree():
    a = simulate_drop(record_every=None).metrics
    b = simulate_drop(record_every=7).metrics
    for name in METRICS:
        assert getattr(a, name) == pytest.approx(getattr(b, name), rel=1e-9)


def test_analytic_free_fall_and_initial_energy():
    p = LanderParams(drop_height_m=0.37, gravity_m_s2=3.721)
    m = simulate_drop(p, duration_s=0.05, record_every=None).metrics
    assert m.touchdown_time == pytest.approx(math.sqrt(2 * 0.37 / 3.721), rel=1e-12)
    assert m.touchdown_velocity == pytest.approx(math.sqrt(2 * 3.721 * 0.37), rel=1e-12)
    # energy at touchdown = potential energy at release (nothing moves inside during the fall)
    y_td = -p.leg_length_m * math.sin(p.rest_angle_rad)
    e_release = p.total_mass_per_leg_kg * p.gravity_m_s2 * (y_td + 0.37) + (
        p.leg_mass_kg * p.gravity_m_s2 * p.leg_com_distance_m * math.sin(p.rest_angle_rad)
    )
    assert m.energy_initial == pytest.approx(e_release, rel=1e-12)


def test_static_rest_carries_the_weight():
    p = LanderParams(drop_height_m=0.0, ground_damping_Ns_per_m=20.0)
    batch = LanderBatch([p])
    c = np.array([p.effective_hinge_damping])
    batch.step(c, np.array([False]), int(1.0 / DEFAULT_SIM_DT))
    forces = []
    for _ in range(2000):
        batch.step(c, np.array([False]), 1)
        forces.append(batch.acc[0, K.A_FN])
    assert np.mean(forces) == pytest.approx(p.total_mass_per_leg_kg * p.gravity_m_s2, rel=1e-3)
    assert abs(batch.state[0, 1]) < 1e-3


def test_negligible_leg_mass_gives_the_drums_constant_force():
    # with a (nearly) massless leg the chassis feels the drum's constant foot force F_c:
    # y'' = F_c / (m/3) - g over the stroke, and the stroke follows from the energy balance
    p = LanderParams(leg_mass_kg=1e-3, drop_height_m=0.3, damped=False, ground_damping_Ns_per_m=0.0)
    r = simulate_drop(p, record_every=1)
    m = r.metrics
    mc = p.chassis_mass_per_leg_kg
    f_c = p.design_foot_force_N
    plateau = f_c / mc - p.gravity_m_s2
    t = r.time - m.touchdown_time
    window = (t > 0.3 * m.deceleration_time) & (t < 0.8 * m.deceleration_time)
    assert np.median(r.acceleration[window]) == pytest.approx(plateau, rel=0.02)
    delta = f_c / p.ground_stiffness_N_per_m  # ground deflection under F_c
    y_expected = (mc * p.gravity_m_s2 * 0.3 + f_c * delta / 2) / (f_c - mc * p.gravity_m_s2)
    assert m.Y_d == pytest.approx(y_expected, rel=0.02)
    assert not m.bottomed_out


def test_ratchet_stops_the_rebound():
    free = simulate_drop(LanderParams(drop_height_m=0.3), record_every=None).metrics
    held = simulate_drop(LanderParams(drop_height_m=0.3), ratchet=True, record_every=None).metrics
    assert held.rebound_height < 0.05 * free.rebound_height
    assert held.max_deflection >= free.max_deflection - 1e-3


def test_bottoming_out_is_a_reported_event_not_a_failure():
    m = simulate_drop(LanderParams(drop_height_m=1.0), record_every=None).metrics
    assert m.bottomed_out and not math.isnan(m.bottom_out_time)
    assert m.max_deflection > LanderParams().stroke_angle_rad
    assert math.isfinite(m.peak_deceleration)


def test_non_finite_state_raises_a_clear_error():
    # a step that cannot resolve the contact is refused before anything runs ...
    p = LanderParams(ground_stiffness_N_per_m=1e12)
    with pytest.raises(ValueError, match="sim_dt = 0.001.*ground_stiffness_N_per_m"):
        simulate_drop(p, sim_dt=1e-3, record_every=None)
    # ... and a state that stops being finite all the same is reported, naming the lander
    batch = LanderBatch([LanderParams()])
    batch.state[0, 1] = np.nan
    batch.step(np.array([0.01]), np.array([False]), 10)
    with pytest.raises(SimulationError, match="lander 0 became non-finite"):
        batch.check_finite()


def test_bad_step_arguments():
    with pytest.raises(ValueError, match="sim_dt"):
        simulate_drop(sim_dt=0.0)
    with pytest.raises(ValueError, match="duration_s"):
        simulate_drop(duration_s=-1.0)
    with pytest.raises(ValueError, match="record_every"):
        simulate_drop(record_every=0)
