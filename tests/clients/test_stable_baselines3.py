"""stable-baselines3's SubprocVecEnv with VecNormalize, and sb3-contrib's RecurrentPPO.

(``tests/test_sb3.py`` has the batched adapter ``vrd_gym.sb3`` with PPO and SAC.)
"""

from __future__ import annotations

import numpy as np
import pytest

import vrd_gym
from vrd_gym.envs import VRDLanderEnv

pytest.importorskip("stable_baselines3")
pytestmark = [pytest.mark.optional, pytest.mark.training]

import torch  # noqa: E402
from stable_baselines3 import PPO  # noqa: E402
from stable_baselines3.common.env_util import make_vec_env  # noqa: E402
from stable_baselines3.common.vec_env import SubprocVecEnv, VecNormalize  # noqa: E402

#: Episodes of at most 100 control steps, so that a short run sees several end.
ENV_KWARGS = {"domain": "table5", "max_episode_steps": 100}


def test_ppo_on_subproc_vec_env_with_vec_normalize():
    """Two forked worker processes each step a single env (fork: the quick start, and the
    env's threads let a process that stepped it fork); VecNormalize's statistics count every
    observation, and PPO trains on the normalised ones: its parameters move, and the episodes
    the Monitor wrappers recorded end within the step limit with a penalty."""
    venv = make_vec_env(VRDLanderEnv, n_envs=2, seed=0, env_kwargs=ENV_KWARGS,
                        vec_env_cls=SubprocVecEnv, vec_env_kwargs={"start_method": "fork"})
    venv = VecNormalize(venv, gamma=0.99)
    try:
        model = PPO("MlpPolicy", venv, n_steps=128, batch_size=64, n_epochs=2, seed=0,
                    device="cpu")
        before = [p.detach().clone() for p in model.policy.parameters()]
        model.learn(512)
        assert model.num_timesteps == 512
        # one observation per step and sub-environment, plus the first resets
        assert venv.obs_rms.count == pytest.approx(512 + 2 + 1e-4)
        assert np.isfinite(venv.obs_rms.mean).all() and (venv.obs_rms.var > 0).all()
        assert any(not torch.equal(a, b)
                   for a, b in zip(before, model.policy.parameters(), strict=True))
        episodes = list(model.ep_info_buffer)
        assert len(episodes) >= 4
        assert all(1 <= e["l"] <= 100 and np.isfinite(e["r"]) and e["r"] < 0 for e in episodes)
        obs = venv.reset()
        assert np.abs(obs).max() <= venv.clip_obs
        actions, _ = model.predict(obs, deterministic=True)
        assert actions.shape == (2, 2) and np.all(np.abs(actions) <= 1.0)
        assert venv.env_method("episode_info", indices=[1])[0].keys() >= {"peak_over_best"}
    finally:
        venv.close()


def test_recurrent_ppo_on_the_batched_adapter():
    """sb3-contrib's RecurrentPPO (an LSTM policy) on ``vrd_gym.sb3.make_vec_env``: it learns
    from whole episodes, and predicts step by step with the recurrent state it carries."""
    sb3_contrib = pytest.importorskip("sb3_contrib")
    venv = vrd_gym.sb3.make_vec_env(4, seed=0, **ENV_KWARGS)
    model = sb3_contrib.RecurrentPPO("MlpLstmPolicy", venv, n_steps=64, batch_size=128,
                                     n_epochs=2, seed=0, device="cpu",
                                     policy_kwargs={"lstm_hidden_size": 32})
    before = [p.detach().clone() for p in model.policy.parameters()]
    model.learn(512)
    assert model.num_timesteps == 512
    assert any(not torch.equal(a, b)
               for a, b in zip(before, model.policy.parameters(), strict=True))
    episodes = list(model.ep_info_buffer)
    assert len(episodes) >= 4 and all(e["l"] <= 100 and e["r"] < 0 for e in episodes)

    obs = venv.reset()
    state, starts = None, np.ones(4, dtype=bool)
    for _ in range(5):
        actions, new_state = model.predict(obs, state=state, episode_start=starts,
                                           deterministic=True)
        assert actions.shape == (4, 2) and np.all(np.abs(actions) <= 1.0)
        assert new_state[0].shape == (1, 4, 32)
        if state is not None:
            assert not np.array_equal(new_state[0], state[0])  # the LSTM carries its state
        obs, _, starts, _ = venv.step(actions)
        state = new_state
