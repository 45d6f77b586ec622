"""The planar lander's environment, vrd_gym/VRDPlanarLander-v0: the single environment."""

from __future__ import annotations

import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from gymnasium.wrappers import RecordVideo

import vrd_gym
from experiments import random_steps_planar
from vrd_gym.envs.planar import PLANAR_DOMAINS, PlanarEnvConfig, VRDPlanarLanderEnv
from vrd_gym.envs.planar.vector import VRDPlanarLanderVectorEnv
from vrd_gym.envs.render import display_available

PASSIVE = np.full(4, -1.0, np.float32)


def _episode(env, seed, actions=None, rng=None, options=None):
    obs, _ = env.reset(seed=seed, options=options)
    total = 0.0
    observations = [obs]
    while True:
        a = actions if actions is not None else rng.uniform(-1.0, 1.0, 4).astype(np.float32)
        obs, r, term, trunc, info = env.step(a)
        observations.append(obs)
        total += r
        if term or trunc:
            return total, info, np.array(observations)


def test_registered_and_runs_an_episode():
    env = gym.make(vrd_gym.PLANAR_ENV_ID)
    assert env.action_space.shape == (4,)
    assert env.observation_space.shape == (16,)
    total, info, obs = _episode(env, 0, PASSIVE)
    assert obs.dtype == np.float32 and np.all(np.isfinite(obs))
    assert info["episode_return"] == pytest.approx(total, abs=1e-9)
    assert all(not (isinstance(v, float) and np.isnan(v)) for v in info.values())


def test_the_return_is_minus_the_weighted_metrics():
    env = VRDPlanarLanderEnv(domain="slopes")
    rng = np.random.default_rng(3)
    for seed in range(4):
        total, info, _ = _episode(env, seed, rng=rng)
        assert total == pytest.approx(-env.config.weighted_metrics(info), abs=1e-9)


def test_seeding_repeats_the_episode():
    env = VRDPlanarLanderEnv(domain="slopes")
    a = _episode(env, 7, rng=np.random.default_rng(0))
    b = _episode(env, 7, rng=np.random.default_rng(0))
    assert a[0] == b[0]
    np.testing.assert_array_equal(a[2], b[2])


@pytest.mark.parametrize("domain", list(PLANAR_DOMAINS))
def test_every_domain_resets(domain):
    env = VRDPlanarLanderEnv(domain=domain)
    for seed in range(3):
        obs, _ = env.reset(seed=seed)
        assert obs.shape == (16,) and np.all(np.isfinite(obs))


def test_bad_arguments_are_one_line_value_errors():
    for kwargs in ({"damper_time_constant": -1.0}, {"ratchet_delay": 2.0}, {"w_fail": -1},
                   {"domain": "mars"}, {"domain": {"slope_deg": (0, 70)}},
                   {"action_mode": "both"}, {"sensor_noise": -0.1}, {"departure_height": 0}):
        with pytest.raises(ValueError) as exc:
            PlanarEnvConfig(**kwargs)
        assert "\n" not in str(exc.value)
        assert next(iter(kwargs)) in str(exc.value) or "slope_deg" in str(exc.value)
    env = VRDPlanarLanderEnv()
    env.reset(seed=0)
    for bad in (np.zeros(3), np.array([0, 0, np.nan, 0]), np.zeros(4, bool), "abcd"):
        with pytest.raises(ValueError, match="action"):
            env.step(bad)


@pytest.mark.parametrize("kwargs", [{}, {"domain": "slopes", "observe_params": True},
                                    {"domain": "small-body", "render_mode": "rgb_array"}])
def test_gymnasium_check_env_warnings_as_errors(kwargs):
    env = gym.make(vrd_gym.PLANAR_ENV_ID, **kwargs)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env.unwrapped, skip_render_check=not display_available())
    env.close()


def test_random_steps_script_smoke():
    assert random_steps_planar.main(["--steps", "5000", "--envs", "8"]) == 0
    assert random_steps_planar.extreme_domain("slopes")["slope_deg"] == {"choices": [-10.0, 10.0]}


@pytest.mark.slow
def test_return_is_minus_the_weighted_metrics_over_many_random_episodes():
    for domain in PLANAR_DOMAINS:
        envs = VRDPlanarLanderVectorEnv(16, domain=domain, max_episode_steps=400)
        rng = np.random.default_rng(5)
        envs.reset(seed=100)
        sums = np.zeros(16)
        checked = 0
        for _ in range(1200):
            _, rew, term, trunc, info = envs.step(rng.uniform(-1, 1, (16, 4)))
            sums += rew
            for i in np.flatnonzero(term | trunc):
                one = {k: v[i].item() for k, v in info.items() if not k.startswith("_")}
                assert sums[i] == pytest.approx(-envs.config.weighted_metrics(one), abs=1e-9)
                assert one["episode_return"] == pytest.approx(sums[i], abs=1e-9)
                assert not any(isinstance(v, float) and np.isnan(v) for v in one.values())
                checked += 1
            sums[term | trunc] = 0.0
        assert checked >= 16


def test_render_rgb_array_and_record_video(tmp_path):
    pytest.importorskip("moviepy")

    env = gym.make(vrd_gym.PLANAR_ENV_ID, render_mode="rgb_array", domain="slopes",
                   max_episode_steps=40)
    env = RecordVideo(env, str(tmp_path / "videos"), episode_trigger=lambda k: True,
                      disable_logger=True)
    env.reset(seed=0)
    frame = env.render()
    assert frame.shape == (360, 480, 3) and frame.dtype == np.uint8
    done = False
    while not done:
        _, _, term, trunc, _ = env.step(np.zeros(4, np.float32))
        done = term or trunc
    env.close()
    assert list((tmp_path / "videos").glob("*.mp4"))


def test_frames_show_the_lander_and_change():
    env = VRDPlanarLanderEnv(render_mode="rgb_array", domain={"slope_deg": 10.0})
    env.reset(seed=0)
    first = env.render()
    for _ in range(60):
        env.step(np.zeros(4, np.float32))
    later = env.render()
    assert first.shape == (360, 480, 3)
    assert (first != later).any()
    assert len(np.unique(first.reshape(-1, 3), axis=0)) > 5  # sky, ground, chassis, legs, text
