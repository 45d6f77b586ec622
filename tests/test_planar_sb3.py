"""stable-baselines3 on the planar lander: its env checker and the batched VecEnv adapter."""

from __future__ import annotations

import warnings

import gymnasium as gym
import numpy as np
import pytest

import vrd_gym
from vrd_gym.envs.planar import VRDPlanarLanderEnv

sb3 = pytest.importorskip("stable_baselines3")
pytestmark = pytest.mark.optional

from stable_baselines3.common.env_checker import check_env  # noqa: E402
from stable_baselines3.common.vec_env import DummyVecEnv, VecEnv  # noqa: E402

from vrd_gym.sb3 import make_planar_vec_env  # noqa: E402


@pytest.mark.parametrize("kwargs", [{}, {"observe_params": True, "domain": "slopes"},
                                    {"action_mode": "ratchet", "domain": "small-body"}])
def test_sb3_check_env_warnings_as_errors(kwargs):
    env = gym.make(vrd_gym.PLANAR_ENV_ID, **kwargs)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env.unwrapped)


def test_adapter_is_bitwise_dummy_vec_env_of_single_envs():
    kwargs = dict(domain="slopes", max_episode_steps=150)
    ours = make_planar_vec_env(3, seed=4, **kwargs)
    assert isinstance(ours, VecEnv)
    ref = DummyVecEnv([lambda: VRDPlanarLanderEnv(**kwargs) for _ in range(3)])
    ref.seed(4)
    np.testing.assert_array_equal(ours.reset(), ref.reset())
    rng = np.random.default_rng(0)
    ends = 0
    for _ in range(350):
        actions = rng.uniform(-1, 1, (3, 4)).astype(np.float32)
        o1, r1, d1, i1 = ours.step(actions)
        o2, r2, d2, i2 = ref.step(actions)
        np.testing.assert_array_equal(o1, o2)
        np.testing.assert_array_equal(r1, r2)
        np.testing.assert_array_equal(d1, d2)
        for a, b in zip(i1, i2, strict=True):
            if "terminal_observation" in b:
                ends += 1
                np.testing.assert_array_equal(a["terminal_observation"], b["terminal_observation"])
                assert a["TimeLimit.truncated"] == b["TimeLimit.truncated"]
                assert a["episode_return"] == b["episode_return"]
    assert ends >= 3
