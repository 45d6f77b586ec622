"""stable-baselines3: its env checker, the batched VecEnv adapter, and PPO and SAC on it."""

from __future__ import annotations

import warnings

import gymnasium as gym
import numpy as np
import pytest

import vrd_gym  # noqa: F401 - registers the environment
from vrd_gym import ENV_ID

sb3 = pytest.importorskip("stable_baselines3")
pytestmark = pytest.mark.optional

import torch  # noqa: E402
from stable_baselines3 import PPO, SAC  # noqa: E402
from stable_baselines3.common.env_checker import check_env  # noqa: E402
from stable_baselines3.common.vec_env import DummyVecEnv, VecEnv  # noqa: E402

from vrd_gym.envs import VRDLanderEnv  # noqa: E402
from vrd_gym.sb3 import make_vec_env  # noqa: E402


@pytest.fixture(autouse=True)
def _one_torch_thread():
    torch.set_num_threads(1)


@pytest.mark.parametrize("kwargs", [{}, {"observe_params": True, "domain": "table5"},
                                    {"action_mode": "ratchet", "sensor_noise": 0.1}])
def test_sb3_check_env_warnings_as_errors(kwargs):
    env = gym.make(ENV_ID, **kwargs)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env.unwrapped)


def test_make_vec_env_is_a_vecenv_with_sb3_semantics():
    venv = make_vec_env(4, seed=0, max_episode_steps=25)
    assert isinstance(venv, VecEnv) and venv.num_envs == 4
    obs = venv.reset()
    assert obs.shape == (4, 9) and obs.dtype == np.float32
    for _ in range(25):
        obs, rew, dones, infos = venv.step(np.zeros((4, 2), np.float32))
        assert rew.shape == (4,) and dones.dtype == np.bool_ and len(infos) == 4
    assert dones.all()
    for info in infos:
        assert info["TimeLimit.truncated"] is True
        assert info["terminal_observation"].shape == (9,)
        assert "peak_over_best" in info and "episode" in info  # metrics, VecMonitor's stats
    np.testing.assert_array_equal(obs, venv.reset())  # reset in the same step (nominal)


def test_terminations_are_not_marked_as_time_limits():
    venv = make_vec_env(2, seed=0)
    venv.reset()
    for _ in range(1500):
        obs, rew, dones, infos = venv.step(np.tile([0.0, 1.0], (2, 1)).astype(np.float32))
        if dones.any():
            break
    assert dones.all()
    assert all(info["TimeLimit.truncated"] is False and info["settled"] for info in infos)


def test_bitwise_identical_to_dummy_vec_env_of_single_envs():
    kwargs = dict(domain="table5", max_episode_steps=120, sensor_noise=0.01)
    ours = make_vec_env(3, seed=9, **kwargs)
    ref = DummyVecEnv([lambda: VRDLanderEnv(**kwargs) for _ in range(3)])
    ref.seed(9)
    np.testing.assert_array_equal(ours.reset(), ref.reset())
    rng = np.random.default_rng(0)
    for _ in range(400):
        actions = rng.uniform(-1, 1, (3, 2)).astype(np.float32)
        o1, r1, d1, i1 = ours.step(actions)
        o2, r2, d2, i2 = ref.step(actions)
        np.testing.assert_array_equal(o1, o2)
        np.testing.assert_array_equal(r1, r2)
        np.testing.assert_array_equal(d1, d2)
        for a, b in zip(i1, i2, strict=True):
            if "terminal_observation" in b:
                np.testing.assert_array_equal(a["terminal_observation"], b["terminal_observation"])
                assert a["TimeLimit.truncated"] == b["TimeLimit.truncated"]
                assert a["peak_over_best"] == b["peak_over_best"]


def test_get_attr_set_attr_env_method_and_env_is_wrapped_honour_indices():
    """The adapter's sub-environment calls give what DummyVecEnv of single envs gives, for
    every form of ``indices`` (None, an int, a list, negative)."""
    kwargs = dict(domain="table5", max_episode_steps=30)
    ours = vrd_gym.sb3.make_vec_env(3, seed=2, render_mode="rgb_array", **kwargs)
    ref = DummyVecEnv([lambda: VRDLanderEnv(render_mode="rgb_array", **kwargs)
                       for _ in range(3)])
    ref.seed(2)
    ours.reset()
    ref.reset()
    actions = np.random.default_rng(3).uniform(-1, 1, (3, 2)).astype(np.float32)
    for _ in range(10):
        ours.step(actions)
        ref.step(actions)
    for indices in (None, 1, [2, 0], [-1]):
        assert ours.get_attr("params", indices) == ref.get_attr("params", indices)
        assert ours.get_attr("render_mode", indices) == ref.get_attr("render_mode", indices)
        for a, b in zip(ours.env_method("render", indices=indices),
                        ref.env_method("render", indices=indices), strict=True):
            np.testing.assert_array_equal(a, b)
        for a, b in zip(ours.env_method("episode_info", indices=indices),
                        ref.env_method("episode_info", indices=indices), strict=True):
            assert a.keys() == b.keys()
            np.testing.assert_array_equal(list(a.values()), list(b.values()))
        assert ours.env_is_wrapped(gym.Wrapper, indices) == ref.env_is_wrapped(gym.Wrapper,
                                                                               indices)
    for venv in (ours, ref):
        venv.set_attr("label", "first", indices=0)
        venv.set_attr("label", "rest", indices=[1, 2])
        assert venv.get_attr("label") == ["first", "rest", "rest"]
        assert venv.get_attr("label", [2]) == ["rest"]
    with pytest.raises(IndexError, match="indices"):
        ours.get_attr("params", [3])


@pytest.mark.training
@pytest.mark.parametrize("algo", ["ppo", "sac"])
def test_ppo_and_sac_train_on_it(algo):
    """A short run of each algorithm on the adapter: it takes the steps asked for, updates the
    network from the landings' rewards, and acts within the action space afterwards."""
    if algo == "ppo":
        venv = make_vec_env(4, seed=0)
        model = PPO("MlpPolicy", venv, n_steps=64, batch_size=128, n_epochs=1, seed=0)
        steps = 512
    else:
        venv = make_vec_env(2, seed=0)
        model = SAC("MlpPolicy", venv, learning_starts=64, batch_size=64, seed=0)
        steps = 200
    before = [p.detach().clone() for p in model.policy.parameters()]
    model.learn(steps)
    assert model.num_timesteps >= steps
    changed = [not torch.equal(a, b)
               for a, b in zip(before, model.policy.parameters(), strict=True)]
    assert any(changed), "no network parameter moved"
    obs = venv.reset()
    actions, _ = model.predict(obs, deterministic=True)
    assert actions.shape == (venv.num_envs, 2) and np.all(np.abs(actions) <= 1.0)
