"""The one episode loop, vrd_gym.policies.rollout: seeding, batching, schedules, parameters,
the planning hook, the histories, and agreement with a hand-written Gymnasium loop."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode

from vrd_gym import ENV_ID, LanderParams
from vrd_gym.envs import EnvConfig, VRDLanderVectorEnv
from vrd_gym.policies import ConstantPolicy, Policy, make_policy, rollout

TABLE5 = EnvConfig(domain="table5")


def test_episodes_are_seeded_and_independent_of_the_batch_size():
    policy = make_policy("constant-force")
    a = rollout(policy, TABLE5, n_episodes=5, seed=1000, batch_size=2)
    b = rollout(policy, TABLE5, n_episodes=5, seed=1000, batch_size=5)
    c = rollout(policy, TABLE5, n_episodes=2, seed=1003)
    np.testing.assert_array_equal(a.returns, b.returns)
    np.testing.assert_array_equal(a.returns[3:], c.returns)
    np.testing.assert_array_equal(a.lengths, b.lengths)
    assert len(set(a.returns.tolist())) == 5 and len(a) == 5
    assert [p.lander_mass_kg for p in a.params] == [p.lander_mass_kg for p in b.params]


def test_an_episode_is_the_single_environment_stepped_by_hand():
    """Episode i of a rollout is the landing of a gym.make environment reset with seed + i."""
    policy = make_policy("skyhook-ratchet")
    run = rollout(policy, TABLE5, n_episodes=3, seed=7)
    for i in range(3):
        env = gym.make(ENV_ID, config=policy.env_config(TABLE5))
        obs, _ = env.reset(seed=7 + i)
        policy.reset(1)
        rewards = []
        while True:
            obs, r, term, trunc, info = env.step(policy.act(obs))
            rewards.append(r)
            if term or trunc:
                break
        assert run.lengths[i] == len(rewards)
        assert run.returns[i] == info["episode_return"]
        assert run.reward_sums[i] == pytest.approx(math.fsum(rewards), abs=1e-12)
        assert run.infos[i]["peak_over_best"] == info["peak_over_best"]


def test_the_return_is_the_sum_of_the_rewards_and_the_histories_are_recorded():
    run = rollout(make_policy("skyhook"), n_episodes=2, seed=0, record=True,
                  record_actions=True)
    h = run.histories
    assert h is not None and run.actions is not None
    assert set(h) == {"t", "y", "vy", "phi", "theta", "acc", "damping", "ratchet", "reward"}
    for i in range(2):
        n = int(run.lengths[i])
        rewards = h["reward"][1: n + 1, i]
        assert np.all(np.isfinite(rewards)) and np.all(np.isnan(h["reward"][n + 1:, i]))
        # the recorded rewards add up to the episode's return (the weighted metrics)
        assert math.fsum(rewards) == pytest.approx(run.returns[i], abs=1e-9)
        assert run.returns[i] == run.infos[i]["episode_return"]
        # time since touchdown at the end of every step; the peak deceleration is the
        # largest chassis deceleration over a step
        np.testing.assert_allclose(h["t"][: n + 1, i], np.arange(n + 1) * 1e-3, rtol=1e-12)
        assert np.nanmax(h["acc"][:, i]) <= run.infos[i]["peak_deceleration"] * (1 + 1e-9)
        assert np.nanmax(h["acc"][:, i]) > 0.5 * run.infos[i]["peak_deceleration"]
        # the actions as the policy gave them, NaN after the end
        assert run.actions.shape[0] == 2 and run.actions.shape[2] == 2
        assert np.all(np.isfinite(run.actions[i, :n])) and np.all(np.isnan(run.actions[i, n:]))
    np.testing.assert_allclose(h["theta"][0], LanderParams().rest_angle_rad)


def test_a_schedule_replays_open_loop_on_given_parameters():
    p = [LanderParams(lander_mass_kg=m) for m in (0.6, 1.2)]
    steps = 300
    sched = np.tile([0.0, -1.0], (steps, 1))
    sched[100:, 1] = 1.0  # the ratchet from 0.1 s on
    run = rollout(sched, params=p, record_actions=True)
    assert run.params == p and len(run) == 2
    assert run.actions is not None
    np.testing.assert_array_equal(run.actions[0, : min(steps, run.lengths[0])],
                                  sched[: min(steps, run.lengths[0])])
    # an episode past the schedule's end repeats its last action
    assert run.lengths.max() > steps
    assert np.all(run.actions[:, steps: int(run.lengths.min())] == sched[-1])
    # the same as a constant policy where the schedule is constant
    const = rollout(ConstantPolicy([0.0, 1.0]), params=p[0])
    same = rollout(np.array([[0.0, 1.0]]), params=p[0])
    assert const.returns[0] == same.returns[0]
    # one schedule per episode
    two = rollout(np.stack([sched, np.tile([1.0, 1.0], (steps, 1))]), params=p[0])
    assert len(two) == 2 and two.returns[0] != two.returns[1]


class _Planner(Policy):
    """A policy that plans with the episodes' parameters: the heaviest lander gets the most
    damping, from what it was told."""

    needs_episode_parameters = True

    def __init__(self) -> None:
        self.told: list[tuple[list[LanderParams], EnvConfig]] = []

    def plan(self, params, config):
        self.told.append((list(params), config))
        m = np.array([q.lander_mass_kg for q in params])
        self._a = np.stack([m / m.max() * 2 - 1, np.ones_like(m)], axis=1)

    def act(self, obs):
        return self._a


def test_a_planning_policy_is_told_each_batch_of_parameters():
    planner = _Planner()
    run = rollout(planner, TABLE5, n_episodes=5, seed=3, batch_size=2)
    assert [len(p) for p, _ in planner.told] == [2, 2, 1]
    assert [q for p, _ in planner.told for q in p] == run.params
    assert all(cfg.kwargs["domain"] == "table5" for _, cfg in planner.told)


def test_the_policy_overrides_and_the_bad_arguments():
    policy = make_policy("passive-linear")
    run = rollout(policy, TABLE5, n_episodes=2, seed=0)
    assert all(p.spring_model == "linear" for p in run.params)
    with pytest.raises(ValueError, match="n_episodes"):
        rollout(policy, n_episodes=0)
    with pytest.raises(ValueError, match="shape"):
        rollout(np.zeros((2, 3, 4, 5)))
    with pytest.raises(ValueError, match="components"):
        rollout(np.zeros((10, 3)))
    with pytest.raises(ValueError, match="finite"):
        rollout(np.full((10, 2), np.nan))
    with pytest.raises(ValueError, match="3 parameter sets for 2 episodes"):
        rollout(policy, params=[LanderParams()] * 3, n_episodes=2)
    venv = VRDLanderVectorEnv(2)
    with pytest.raises(ValueError, match="DISABLED"):
        rollout(policy, vector_env=venv, n_episodes=2)
    disabled = VRDLanderVectorEnv(2, autoreset_mode=AutoresetMode.DISABLED)
    with pytest.raises(ValueError, match="lacks"):  # the linear spring the policy needs
        rollout(policy, vector_env=disabled, n_episodes=2)
    reused = VRDLanderVectorEnv(2, config=policy.env_config(TABLE5),
                                autoreset_mode=AutoresetMode.DISABLED)
    np.testing.assert_array_equal(rollout(policy, vector_env=reused, seed=0).returns, run.returns)


def test_the_environment_by_its_gymnasium_id():
    a = rollout(make_policy("constant-force"), TABLE5, n_episodes=2, seed=5, env=ENV_ID)
    b = rollout(make_policy("constant-force"), TABLE5, n_episodes=2, seed=5)
    np.testing.assert_array_equal(a.returns, b.returns)
