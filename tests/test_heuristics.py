"""The heuristic controllers: their control laws, and every one on every scenario group."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest

from vrd_gym import ENV_ID, LanderParams
from vrd_gym.benchmark import SUITE, evaluate
from vrd_gym.envs import EnvConfig, lander_observation_layout
from vrd_gym.policies import (
    ConstantForce,
    RatchetAtInversion,
    Skyhook,
    make_policy,
    policy_names,
    rollout,
)

HEURISTICS = policy_names("heuristics")
LAYOUT = lander_observation_layout(c_max=0.2)


def _episode(policy, **env_kwargs):
    """Run one nominal episode step by step; returns the observations, actions and last info."""
    env = gym.make(ENV_ID, **{**env_kwargs, **policy.env_overrides})
    obs, _ = env.reset(seed=0)
    policy.reset()
    observations, actions = [obs], []
    while True:
        a = policy.act(obs)
        actions.append(a)
        obs, _, term, trunc, info = env.step(a)
        observations.append(obs)
        if term or trunc:
            return np.array(observations), np.array(actions), info


def test_names_and_factories():
    assert set(HEURISTICS) == {"ratchet-at-inversion", "constant-force", "skyhook",
                               "skyhook-ratchet", "ratchet-at-inversion-linear",
                               "constant-force-linear", "skyhook-ratchet-linear"}
    for name in HEURISTICS:
        h = make_policy(name)
        assert h.name == name and h.kind == "heuristic" and h.description
        assert h.env_overrides["action_mode"] == "damping+ratchet"
        assert h.env_overrides["spring"] == ("linear" if name.endswith("-linear") else "vrd")
    assert make_policy("skyhook-ratchet").description != make_policy("skyhook").description
    with pytest.raises(ValueError, match="constant-force"):
        make_policy("pid")


def test_ratchet_engages_at_the_inversion_point_and_stays():
    obs, act, info = _episode(RatchetAtInversion())
    vy = LAYOUT.decode(obs[:-1])["velocity_m_s"]
    engaged = act[:, 1] > 0
    first = int(np.argmax(engaged))
    assert engaged.any() and engaged[first:].all()
    assert (vy[1:first] < 0).all() and vy[first] >= 0  # the chassis' first standstill
    np.testing.assert_array_equal(act[:, 0], -1.0)  # damper open throughout
    # the ratchet keeps the drum's energy: far less rebound than the passive leg
    passive = rollout(make_policy("passive-vrd")).infos[0]
    assert info["rebound_height"] < 0.2 * passive["rebound_height"]


def test_constant_force_stops_the_nominal_drop_in_the_stroke():
    obs, act, info = _episode(ConstantForce())
    assert not info["bottomed_out"] and not info["crashed"] and info["settled"]
    assert info["peak_over_best"] < 2.0  # the passive VRD: 3.2
    passive = rollout(make_policy("passive-vrd")).infos[0]
    assert info["episode_return"] > passive["episode_return"] + 4.0
    # it commands damping during the stroke, within the range, then holds the ratchet
    assert (act[:, 0] > -1.0).any() and (np.abs(act) <= 1.0).all()


def test_constant_force_law_in_numbers():
    """At touchdown the law asks c = (F* - F_d) (s cos theta_0)^2 / v_0 - c_p."""
    p = LanderParams()
    h = ConstantForce(stroke_fraction=1.0)
    env = gym.make(ENV_ID)
    obs, _ = env.reset(seed=0)
    h.reset()
    a = h.act(obs)
    v0 = p.touchdown_speed_m_s
    force = p.lander_mass_kg / 3 * (p.gravity_m_s2 + v0**2 / (2 * p.available_stroke_m))
    lever = p.leg_length_m * math.cos(p.rest_angle_rad)
    c = (force - p.design_foot_force_N) * lever**2 / v0 - p.hinge_damping_Nms_per_rad
    assert a[0] == pytest.approx(2 * c / 0.2 - 1, abs=1e-4)


def test_gravity_is_measured_from_the_accelerometer():
    h = ConstantForce()
    env = gym.make(ENV_ID, domain={"gravity_m_s2": "mars"}, **h.env_overrides)
    obs, _ = env.reset(seed=0)
    h.reset()
    for _ in range(5):
        obs, *_ = env.step(h.act(obs))
    h.act(obs)
    assert h.gravity[0] == pytest.approx(3.721, abs=2e-3)


def test_skyhook_damps_only_when_the_damper_can_push_against_the_chassis_velocity():
    h = Skyhook(c_sky=8.0)
    m = {"vy": np.array([-2.0, -2.0, 1.0]), "rate": np.array([10.0, -10.0, -5.0]),
         "lever": np.array([0.13, 0.13, 0.2])}
    c = h.damping(m)
    assert c[0] == pytest.approx(8.0 * 2.0 * 0.13 / 10.0)  # falling, compressing
    assert c[1] == pytest.approx(h.c_min + h.c_passive)  # falling, extending: not realisable
    assert c[2] == pytest.approx(8.0 * -1.0 * 0.2 / -5.0)  # rising, extending
    with pytest.raises(ValueError):
        Skyhook(c_sky=-1.0)
    with pytest.raises(ValueError):
        ConstantForce(stroke_fraction=0.0)
    with pytest.raises(ValueError, match="VRD"):
        ConstantForce(spring="preloaded-zero-stiffness")
    with pytest.raises(ValueError, match="spring"):
        Skyhook(spring="coil")


def test_single_and_batched_observations_agree():
    env = gym.make_vec(ENV_ID, num_envs=3, domain="table5")
    obs, _ = env.reset(seed=5)
    batched, single = make_policy("constant-force"), [make_policy("constant-force")
                                                       for _ in range(3)]
    batched.reset(3)
    for s in single:
        s.reset()
    for _ in range(30):
        a = batched.act(obs)
        for i, s in enumerate(single):
            np.testing.assert_allclose(s.act(obs[i]), a[i])
        obs, *_ = env.step(a)


@pytest.mark.slow
def test_every_heuristic_runs_on_every_scenario_group():
    policies = [make_policy(n) for n in HEURISTICS]
    ev = evaluate(policies, episodes=3)
    assert len(ev.results) == len(HEURISTICS) * len(SUITE)
    for r in ev.results:
        assert math.isfinite(r.metrics["return_mean"]) and r.metrics["crash_rate"] == 0.0
    # the ratchet keeps every heuristic with it from bouncing back on the nominal drop
    for name in ("ratchet-at-inversion", "constant-force", "skyhook-ratchet",
                 "ratchet-at-inversion-linear"):
        assert ev.result(name, "nominal").metrics["rebound_height_mean"] < 0.07


def test_the_controllers_read_the_sensor_channels_only():
    """With the privileged channels appended (observe_params) a controller reads the same
    sensors and lands the same way."""
    plain = rollout(make_policy("constant-force"), EnvConfig(domain="table5"), n_episodes=2,
                    seed=4)
    wide = rollout(make_policy("constant-force"), EnvConfig(domain="table5",
                                                            observe_params=True),
                   n_episodes=2, seed=4)
    np.testing.assert_array_equal(plain.returns, wide.returns)


def test_constant_force_on_the_linear_leg_subtracts_the_springs_torque():
    law = make_policy("constant-force-linear")
    assert isinstance(law, ConstantForce) and law.env_overrides["spring"] == "linear"
    k_lin = LanderParams(spring_model="linear").spring_torque_parameters()[1]
    assert law.spring_rate == k_lin > 0.0 and ConstantForce().spring_rate == 0.0
    law.reset(3)
    phi, lever = np.array([0.0, 0.1, 0.3]), np.array([0.1, 0.1, 0.05])
    force = law.spring_foot_force({"phi": phi, "lever": lever})
    np.testing.assert_allclose(force, k_lin * phi / lever)  # Eq 25's torque over the lever
    with pytest.raises(ValueError, match="spring = 'preloaded'"):
        ConstantForce(spring="preloaded")


def test_constant_force_linear_stops_the_nominal_drop_that_the_ratchet_alone_bottoms_out():
    cfg = EnvConfig(spring="linear")
    law = rollout(make_policy("constant-force-linear"), cfg)
    ratchet = rollout(make_policy("ratchet-at-inversion-linear"), cfg)
    assert not law.infos[0]["bottomed_out"] and ratchet.infos[0]["bottomed_out"]
    assert law.returns[0] > ratchet.returns[0]
