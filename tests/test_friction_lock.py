"""The friction lock (docs/model.md §10): a foot whose friction exceeds the wedge's sticking
ratio holds the leg at its rest angle; the environment flags such landings and the benchmark
counts them apart."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from experiments import friction_lock
from vrd_gym.benchmark import SUITE, evaluate
from vrd_gym.benchmark.report import friction_lock_note, markdown_tables
from vrd_gym.envs import VRDLanderEnv, VRDLanderVectorEnv
from vrd_gym.params import LanderParams
from vrd_gym.policies import make_policy
from vrd_gym.simulation import simulate_drop

#: A friction band far below any speed of the foot: Coulomb's law without its regularisation.
EXACT_BAND = 1e-9


def test_the_sticking_friction_of_table_2():
    p = LanderParams()
    cot = 1.0 / math.tan(abs(p.rest_angle_rad))
    assert math.degrees(p.rest_angle_rad) == pytest.approx(-58.92, abs=0.01)
    assert cot == pytest.approx(0.6027, abs=1e-4)
    # cot|theta_0| (1 - m_l a / (s M_t)), by hand
    share = 0.02 * (0.5 * 0.2527) / (0.2527 * (0.9 / 3 + 0.02))
    assert p.sticking_friction == pytest.approx(cot * (1 - share), rel=1e-12)
    assert p.sticking_friction == pytest.approx(0.5839, abs=1e-4)
    # a massless leg's wedge: cot|theta_0| itself
    assert p.replace(leg_mass_kg=1e-9).sticking_friction == pytest.approx(cot, rel=1e-6)


@pytest.mark.parametrize("changes", [{}, {"lander_mass_kg": 1.88, "gravity_m_s2": 11.77},
                                     {"lander_mass_kg": 0.47, "gravity_m_s2": 0.98},
                                     {"leg_mass_kg": 0.08}])
def test_above_the_sticking_friction_the_leg_stays_at_rest_below_it_turns(changes):
    p = LanderParams(friction_velocity_tolerance_m_s=EXACT_BAND, **changes)
    mu = p.sticking_friction

    def deflection(friction: float) -> tuple[float, float]:
        r = simulate_drop(p.replace(ground_friction=friction), duration_s=0.3, record_every=1)
        loaded = r.ground_force > 0.0
        assert loaded.sum() > 100  # the foot is pressed throughout the deceleration
        return float(np.max(np.abs(r.phi[loaded]))), float(np.max(r.ground_force))

    held, peak = deflection(mu + 1e-3)
    assert held < 1e-8 and peak > 0.0  # the leg at its rest angle, to round-off
    slips, _ = deflection(mu - 1e-3)
    assert slips > 1e3 * held and slips > 1e-6  # just below: the foot slides, the leg turns
    strokes, _ = deflection(0.0)
    assert strokes > 0.05 * p.stroke_angle_rad  # without friction: the leg strokes


def test_the_environment_flags_a_locked_landing():
    locked = VRDLanderEnv(domain={"ground_friction": 0.6})
    free = VRDLanderEnv(domain={"ground_friction": 0.3})
    for env, expect in ((locked, True), (free, False)):
        env.reset(seed=0)
        while True:
            *_, term, trunc, info = env.step(np.array([-1.0, -1.0], np.float32))
            if term or trunc:
                break
        assert info["friction_locked"] is expect
        if expect:  # the chassis bounces on the ground spring: it never settles
            assert not info["settled"] and info["rebound_over_stroke"] > 1.0
    # no friction, no lock, however little the leg turns
    assert not VRDLanderEnv(drop_height=0.01).episode_info()["friction_locked"]
    # the vector env's compiled infos say the same
    venv = VRDLanderVectorEnv(2, domain={"ground_friction": (0.3, 0.6)})
    venv.reset(seed=0, options={"params": [LanderParams(ground_friction=0.6),
                                           LanderParams(ground_friction=0.3)]})
    for _ in range(1500):
        *_, term, trunc, infos = venv.step(np.full((2, 2), -1.0))
        if (term | trunc).all():
            break
    assert list(infos["friction_locked"]) == [True, False]


def test_the_benchmark_counts_the_locked_landings_apart():
    ev = evaluate([make_policy("passive-vrd"), make_policy("constant-force")], [SUITE["table5"]],
                  episodes=40)
    rates = {r.policy: r.metrics["friction_locked_rate"] for r in ev.results}
    assert rates["passive-vrd"] == rates["constant-force"] > 0.0  # the model's, not a policy's
    records = ev.results[0].cases[0].records
    assert set(np.unique(records["friction_locked"])) == {0.0, 1.0}
    note = friction_lock_note(ev, "table5")
    k = int(round(rates["passive-vrd"] * 40))
    assert f"{k} of 40 landings" in note and "for every policy" in note
    assert note in markdown_tables(ev)
    nominal = evaluate([make_policy("passive-vrd")], [SUITE["nominal"]], episodes=1)
    assert friction_lock_note(nominal, "nominal") == ""


def test_the_friction_lock_study_runs(capsys):
    assert friction_lock.main(["--episodes", "12", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["wedge"]["sticking_friction"] == pytest.approx(LanderParams().sticking_friction)
    assert out["wedge"]["deflection_above_rad"] < 1e-8 < out["wedge"]["deflection_below_rad"]
    locked = [r["ground_friction"] for r in out["nominal"] if r["friction_locked"]]
    assert min(locked) == 0.55 and 0.6 in locked
    assert out["table5"]["same_landings"] and out["table5"]["episodes"] == 12
