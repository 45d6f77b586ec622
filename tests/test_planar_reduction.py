"""A flat, vertical, level landing of the planar lander is the one-third model (docs/planar_model.md
§4 and §10): trajectory and every metric, for every spring model, damped and undamped, with and
without friction."""

import math

import numpy as np
import pytest

from vrd_gym.params import SPRING_MODELS
from vrd_gym.params_planar import PlanarLanderParams
from vrd_gym.physics import planar_kernel as PK
from vrd_gym.simulation import simulate_drop
from vrd_gym.simulation_planar import PlanarLanderBatch, simulate_planar_landing

#: The planar energies are the whole lander's: three one-third models...
EXTENSIVE = {"E_d", "dissipated_hinge", "dissipated_ground", "dissipated_friction",
             "dissipated_end_stop", "dissipated_ratchet", "energy_balance_error"}
#: ...plus the chassis' potential m g h above its hinges.
POTENTIAL = {"energy_initial", "energy_final"}
BOUND = 1e-9
STEP = 5e-5  # the one-third core's default step; the planar one is run at the same step


def _compare(params: PlanarLanderParams, duration_s: float, ratchet: bool = False):
    """Largest relative differences of the metrics and of the trajectories, and whether the
    one-third kernel let its ground damper pull in some step (its ground force negative: the
    planar kernel does the same in that step, and keeps the contact off in the next, docs §6)."""
    planar = simulate_planar_landing(params, sim_dt=STEP, duration_s=duration_s, record_every=1,
                                     ratchet=ratchet)
    third = simulate_drop(params.leg, sim_dt=STEP, duration_s=duration_s, record_every=1,
                          ratchet=ratchet)
    offset = params.chassis_mass_kg * params.leg.gravity_m_s2 * params.chassis_com_height_m
    worst = {}
    for name, ours in third.metrics.to_dict().items():
        theirs = getattr(planar.metrics, name)
        if isinstance(ours, bool):
            worst[name] = 0.0 if ours == theirs else math.inf
            continue
        if name in EXTENSIVE:
            theirs = theirs / 3.0
        if name in POTENTIAL:
            theirs = (theirs - offset) / 3.0
        if name == "energy_balance_error":  # a scheme error, not a state: its own bound below
            continue
        if math.isnan(ours) and math.isnan(theirs):
            continue
        worst[name] = abs(theirs - ours) / max(abs(ours), 1e-12)
    s = planar.states
    traj = {
        "y": np.abs(s[:, PK.STATE.Y] - third.y).max() / np.ptp(third.y),
        "phi1": np.abs(s[:, PK.STATE.PHI1] - third.phi).max() / np.ptp(third.phi),
        "phi23": np.abs(s[:, PK.STATE.PHI23] - third.phi).max() / np.ptp(third.phi),
        "vy": np.abs(s[:, PK.STATE.VY] - third.vy).max() / np.ptp(third.vy),
    }
    out_of_plane = max(np.abs(s[:, PK.STATE.X]).max(), np.abs(s[:, PK.STATE.PITCH]).max())
    pulled = bool(np.any(third.ground_force[1:] < 0.0))
    return worst, traj, out_of_plane, pulled, planar, third


CASES = [(spring, damped, mu) for spring in SPRING_MODELS for damped in (True, False)
         for mu in (0.0, 0.3)]


@pytest.mark.parametrize("spring, damped, mu", CASES,
                         ids=[f"{s}-{'damped' if d else 'undamped'}-mu{m}" for s, d, m in CASES])
def test_flat_vertical_level_landing_is_the_one_third_model(spring, damped, mu):
    params = PlanarLanderParams().with_leg(spring_model=spring, damped=damped, ground_friction=mu)
    # the stroke, the inversion point and the liftoff (docs §10: past them the two-sided preload
    # makes the symmetric flight parametrically unstable, a mode the one-third model lacks)
    worst, traj, out_of_plane, pulled, planar, third = _compare(params, 0.2)
    assert third.metrics.inverted and third.metrics.lifted_off
    bad = {k: v for k, v in worst.items() if v > BOUND}
    assert not bad, bad
    assert max(traj.values()) < BOUND, traj
    assert out_of_plane < BOUND  # x [m] and pitch [rad] stay at round-off growth
    assert planar.metrics.energy_balance_error / 3 < 1e-3 * third.metrics.energy_initial


@pytest.mark.parametrize("spring", ["linear", "vrd-eq27"])
@pytest.mark.parametrize("ratchet", [False, True])
def test_whole_landing_without_a_two_sided_preload(spring, ratchet):
    """Springs whose rest is not a stiff two-sided stop: the whole second agrees, ratchets too."""
    params = PlanarLanderParams().with_leg(spring_model=spring, ground_friction=0.3)
    worst, traj, out_of_plane, pulled, planar, third = _compare(params, 1.0, ratchet)
    assert not pulled
    bad = {k: v for k, v in worst.items() if v > BOUND}
    assert not bad, bad
    assert max(traj.values()) < BOUND, traj


def test_the_symmetric_flight_is_parametrically_unstable_at_any_step():
    """The reason the two-sided preloads part from the one-third model after the liftoff: a
    round-off asymmetry (leg 1 against legs 2-3, with pitch) grows exponentially in flight, at the
    same rate whatever the step, and does not grow with the linear spring (docs §10)."""
    def asymmetry(spring, dt):
        p = PlanarLanderParams().with_leg(spring_model=spring)
        r = simulate_planar_landing(p, sim_dt=dt, duration_s=0.3, record_every=int(5e-3 / dt))
        s = r.states
        a = np.abs(s[:, PK.STATE.PHI1] - s[:, PK.STATE.PHI23]) + np.abs(s[:, PK.STATE.PITCH])
        return r.time, a

    t, coarse = asymmetry("vrd", 5e-5)
    _, fine = asymmetry("vrd", 1e-5)
    window = (t > 0.2) & (t < 0.3)  # in flight after the liftoff
    rate_coarse = np.polyfit(t[window], np.log(coarse[window]), 1)[0]
    rate_fine = np.polyfit(t[window], np.log(fine[window]), 1)[0]
    assert rate_coarse > 100.0 and rate_fine > 100.0  # e-folding in under 10 ms
    assert rate_coarse == pytest.approx(rate_fine, rel=0.3)
    _, linear = asymmetry("linear", 5e-5)
    assert linear.max() < 1e-12


def test_batched_and_single_planar_landers_are_bitwise_identical():
    params = [PlanarLanderParams(slope_deg=a, touchdown_horizontal_velocity_m_s=v,
                                 touchdown_pitch_deg=p).with_leg(spring_model=s, ground_friction=m)
              for a in (-10.0, 0.0, 8.0) for v in (-0.4, 0.3) for p in (-3.0, 0.0, 2.0, 4.0)
              for s, m in (("vrd", 0.3), ("linear", 0.0), ("preloaded", 0.6))]
    params = params + params[:7]
    assert len(params) > PK.PARALLEL_THRESHOLD and len(params) % PK.BLOCK != 0
    batch = PlanarLanderBatch(params)
    n = len(params)
    damping = np.column_stack([np.linspace(0.0, 0.1, n), np.linspace(0.05, 0.0, n)])
    ratchet = np.column_stack([np.arange(n) % 3 == 0, np.arange(n) % 2 == 0])
    for _ in range(20):
        batch.step(damping, ratchet, 25)
    for i in (0, 7, 31, 32, n - 1):
        one = PlanarLanderBatch([params[i]])
        for _ in range(20):
            one.step(damping[i : i + 1], ratchet[i : i + 1], 25)
        assert np.array_equal(one.state[0], batch.state[i])
        assert np.array_equal(one.acc[0], batch.acc[i], equal_nan=True)
