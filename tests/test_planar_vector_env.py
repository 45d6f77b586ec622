"""The planar lander's native vector environment: bitwise equal to single environments."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode

import vrd_gym
from vrd_gym.envs.planar import VRDPlanarLanderEnv
from vrd_gym.envs.planar.vector import VRDPlanarLanderVectorEnv

N = 3
STEPS = 700


def _actions(steps, n, seed=0):
    rng = np.random.default_rng(seed)
    a = rng.uniform(-1.0, 1.0, (steps, n, 4))
    a[:, :, 0] = np.where(np.arange(steps)[:, None] < 60, 1.0, a[:, :, 0])  # end some early
    return a


def _single_runs(kwargs, actions, seed, mode):
    """What N single environments give under the vector env's autoreset ``mode``."""
    n = actions.shape[1]
    out = []
    for i in range(n):
        env = VRDPlanarLanderEnv(**kwargs)
        obs, _ = env.reset(seed=seed + i)
        rows = [(obs, 0.0, False, False, None)]
        pending = finished = False
        for k in range(actions.shape[0]):
            if mode is AutoresetMode.DISABLED and finished:
                rows.append((rows[-1][0], 0.0, False, False, None))
                continue
            if mode is AutoresetMode.NEXT_STEP and pending:
                obs, _ = env.reset()
                rows.append((obs, 0.0, False, False, None))
                pending = False
                continue
            obs, r, term, trunc, info = env.step(actions[k, i].astype(np.float32))
            done = term or trunc
            if done and mode is AutoresetMode.SAME_STEP:
                final = (obs, info)
                obs, _ = env.reset()
                rows.append((obs, r, term, trunc, final))
            else:
                rows.append((obs, r, term, trunc, info if done else None))
            pending = done
            finished = finished or done
        out.append(rows)
    return out


@pytest.mark.parametrize("mode", [AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP,
                                  AutoresetMode.DISABLED])
def test_vector_env_is_bitwise_single_envs(mode):
    kwargs = {"domain": "slopes", "max_episode_steps": 300}
    actions = _actions(STEPS, N)
    singles = _single_runs(kwargs, actions, 11, mode)
    envs = VRDPlanarLanderVectorEnv(N, autoreset_mode=mode, **kwargs)
    obs, _ = envs.reset(seed=11)
    ends = 0
    for i in range(N):
        np.testing.assert_array_equal(obs[i], singles[i][0][0])
    for k in range(STEPS):
        obs, rew, term, trunc, info = envs.step(actions[k].astype(np.float32))
        for i in range(N):
            s_obs, s_r, s_term, s_trunc, s_info = singles[i][k + 1]
            np.testing.assert_array_equal(obs[i], s_obs)
            assert rew[i] == s_r and term[i] == s_term and trunc[i] == s_trunc
            if s_info is not None:
                ends += 1
                if mode is AutoresetMode.SAME_STEP:
                    np.testing.assert_array_equal(info["final_obs"][i], s_info[0])
                    vec_info, single_info = info["final_info"], s_info[1]
                else:
                    vec_info, single_info = info, s_info
                for key, value in single_info.items():
                    assert vec_info[f"_{key}"][i]
                    assert vec_info[key][i] == value, key
    assert ends >= N  # every sub-environment ended an episode at least once


def test_make_vec_and_attributes():
    envs = gym.make_vec(vrd_gym.PLANAR_ENV_ID, num_envs=2, domain="lunar")
    assert isinstance(envs, VRDPlanarLanderVectorEnv)
    envs.reset(seed=0)
    assert envs.get_attr("params")[0].leg.gravity_m_s2 == pytest.approx(1.62)
    assert len(envs.call("episode_info")) == 2
    envs.set_attr("tag", ["a", "b"])
    assert envs.get_attr("tag") == ("a", "b")
    with pytest.raises(AttributeError):
        envs.set_attr("state", 0)
    with pytest.raises(ValueError, match="actions"):
        envs.step(np.zeros((2, 2)))
    with pytest.raises(ValueError, match="not finite"):
        envs.step(np.full((2, 4), np.nan))
    q = envs.quantities()
    assert set(q) >= {"t", "x", "y", "pitch", "phi1", "phi23", "damping1", "ratchet23"}
    with pytest.raises(ValueError, match="autoreset_mode"):
        VRDPlanarLanderVectorEnv(2, autoreset_mode="sometimes")
