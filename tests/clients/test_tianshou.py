"""Tianshou's PPO on its own vector envs (DummyVectorEnv to train, SubprocVectorEnv to test).

Tianshou refuses a replay buffer that holds a NaN (``MalformedBufferError``), infos included:
it takes the env because the info is free of NaN (an episode's times that never happened and
its undefined ratios are ``inf``).
"""

from __future__ import annotations

import numpy as np
import pytest

from vrd_gym.envs import VRDLanderEnv

pytest.importorskip("tianshou")
pytestmark = [pytest.mark.optional, pytest.mark.training]

import torch  # noqa: E402
from tianshou.algorithm import PPO  # noqa: E402
from tianshou.algorithm.modelfree.reinforce import ProbabilisticActorPolicy  # noqa: E402
from tianshou.algorithm.optim import AdamOptimizerFactory  # noqa: E402
from tianshou.data import Collector, VectorReplayBuffer  # noqa: E402
from tianshou.env import DummyVectorEnv, SubprocVectorEnv  # noqa: E402
from tianshou.trainer import OnPolicyTrainerParams  # noqa: E402
from tianshou.utils.net.common import Net  # noqa: E402
from tianshou.utils.net.continuous import (  # noqa: E402
    ContinuousActorProbabilistic,
    ContinuousCritic,
)
from torch.distributions import Independent, Normal  # noqa: E402

#: Episodes of at most 60 control steps on the randomised domain.
ENV_KWARGS = {"domain": "table5", "max_episode_steps": 60}


def gaussian(loc_scale: tuple[torch.Tensor, torch.Tensor]) -> Independent:
    loc, scale = loc_scale
    return Independent(Normal(loc, scale), 1)


def test_tianshou_ppo_on_its_vector_envs():
    """Two epochs of 512 steps on four envs in one process: the steps are taken, the networks
    move and stay finite, and the forked test envs' episodes end within the step limit with
    a penalty."""
    train_envs = DummyVectorEnv([lambda: VRDLanderEnv(**ENV_KWARGS) for _ in range(4)])
    test_envs = SubprocVectorEnv([lambda: VRDLanderEnv(**ENV_KWARGS) for _ in range(2)],
                                 context="fork")
    try:
        train_envs.seed(0)
        test_envs.seed(100)
        env = VRDLanderEnv(**ENV_KWARGS)
        obs_shape, act_shape = env.observation_space.shape, env.action_space.shape
        actor = ContinuousActorProbabilistic(
            preprocess_net=Net(state_shape=obs_shape, hidden_sizes=[32, 32],
                               activation=torch.nn.Tanh),
            action_shape=act_shape, unbounded=True)
        critic = ContinuousCritic(preprocess_net=Net(state_shape=obs_shape,
                                                     hidden_sizes=[32, 32],
                                                     activation=torch.nn.Tanh))
        # the action space is [-1, 1]: clipped to it, not rescaled
        policy = ProbabilisticActorPolicy(actor=actor, dist_fn=gaussian,
                                          action_space=env.action_space,
                                          action_scaling=False, action_bound_method="clip")
        algorithm = PPO(policy=policy, critic=critic, optim=AdamOptimizerFactory(lr=3e-4))
        before = [p.detach().clone() for p in algorithm.parameters()]
        train_collector = Collector(algorithm, train_envs, VectorReplayBuffer(1024, 4))
        test_collector = Collector(algorithm, test_envs)
        result = algorithm.run_training(OnPolicyTrainerParams(
            training_collector=train_collector, test_collector=test_collector,
            max_epochs=2, epoch_num_steps=512, collection_step_num_env_steps=256,
            update_step_num_repetitions=2, batch_size=128, test_step_num_episodes=2,
            verbose=False, show_progress=False))
        # at most 60 steps an episode: all but the last one of each env have ended
        assert result.train_step == 1024 and result.train_episode >= (1024 - 4 * 60) // 60
        assert result.update_step > 0
        after = list(algorithm.parameters())
        assert any(not torch.equal(a, b) for a, b in zip(before, after, strict=True))
        assert all(torch.isfinite(p).all() for p in after)
        stats = test_collector.collect(n_episode=4, reset_before_collect=True)
        assert stats.n_collected_episodes == 4
        assert np.all(stats.lens <= 60) and np.all(np.isfinite(stats.returns))
        assert np.all(stats.returns < 0.0)
    finally:
        train_envs.close()
        test_envs.close()
