"""skrl: ``wrap_env`` on the native vector env, its ``render()``, and a short PPO run.

skrl's trainers reuse the observation a vector env returns after an episode's end as the
next episode's first one: the env runs in ``SAME_STEP`` autoreset (in ``NEXT_STEP`` every
episode would be followed by a step whose action is ignored, trained on as if it were not).
"""

from __future__ import annotations

import numpy as np
import pytest
from gymnasium.vector import AutoresetMode

from vrd_gym.envs import VRDLanderVectorEnv

pytest.importorskip("skrl")
pytestmark = [pytest.mark.optional, pytest.mark.training]

import torch  # noqa: E402
from skrl.agents.torch import ExperimentCfg  # noqa: E402
from skrl.agents.torch.ppo import PPO, PPO_CFG  # noqa: E402
from skrl.envs.wrappers.torch import wrap_env  # noqa: E402
from skrl.memories.torch import RandomMemory  # noqa: E402
from skrl.models.torch import DeterministicMixin, GaussianMixin, Model  # noqa: E402
from skrl.trainers.torch import SequentialTrainer, SequentialTrainerCfg  # noqa: E402

N_ENVS, MAX_STEPS = 4, 60


class Policy(GaussianMixin, Model):
    def __init__(self, observation_space, action_space, device):
        Model.__init__(self, observation_space=observation_space, action_space=action_space,
                       device=device)
        GaussianMixin.__init__(self, clip_actions=True)
        self.net = torch.nn.Sequential(torch.nn.Linear(self.num_observations, 32),
                                       torch.nn.Tanh(), torch.nn.Linear(32, self.num_actions))
        self.log_std = torch.nn.Parameter(torch.zeros(self.num_actions))

    def compute(self, inputs, role=""):
        return self.net(inputs["observations"]), {"log_std": self.log_std}


class Value(DeterministicMixin, Model):
    def __init__(self, observation_space, action_space, device):
        Model.__init__(self, observation_space=observation_space, action_space=action_space,
                       device=device)
        DeterministicMixin.__init__(self)
        self.net = torch.nn.Sequential(torch.nn.Linear(self.num_observations, 32),
                                       torch.nn.Tanh(), torch.nn.Linear(32, 1))

    def compute(self, inputs, role=""):
        return self.net(inputs["observations"]), {}


def make_env() -> VRDLanderVectorEnv:
    return VRDLanderVectorEnv(N_ENVS, render_mode="rgb_array", domain="table5",
                              max_episode_steps=MAX_STEPS,
                              autoreset_mode=AutoresetMode.SAME_STEP)


def test_wrap_env_sees_a_vector_env_and_renders_it():
    """``wrap_env`` takes the native env as a Gymnasium vector env (the single spaces, torch
    tensors of the batch), and its ``render()`` (through ``call("render")``) gives the env's
    frames."""
    native = make_env()
    env = wrap_env(native)
    assert env.num_envs == N_ENVS and env.observation_space == native.single_observation_space
    assert env.action_space == native.single_action_space
    obs, _ = env.reset()
    assert obs.shape == (N_ENVS, 9) and obs.dtype == torch.float32
    obs, rew, term, trunc, _ = env.step(torch.zeros(N_ENVS, 2))
    assert rew.shape == term.shape == trunc.shape == (N_ENVS, 1)
    frames = env.render()
    assert len(frames) == N_ENVS and frames[0].shape == (360, 480, 3)
    for a, b in zip(frames, native.render(), strict=True):
        np.testing.assert_array_equal(a, b)
    env.close()


def test_skrl_ppo_short_run(tmp_path):
    """256 trainer steps on four landers (the trainer renders every 64): eight PPO updates with
    finite losses, the networks move, and the episodes skrl counted end within the step limit
    with a penalty."""
    env = wrap_env(make_env())
    device = env.device
    models = {"policy": Policy(env.observation_space, env.action_space, device),
              "value": Value(env.observation_space, env.action_space, device)}
    # an interval beyond the run: skrl tracks the episodes, and writes nothing
    experiment = ExperimentCfg(directory=str(tmp_path), write_interval=10**9,
                               checkpoint_interval=0)
    cfg = PPO_CFG(rollouts=32, learning_epochs=2, mini_batches=2, learning_rate=3e-4,
                  experiment=experiment)
    agent = PPO(models=models, memory=RandomMemory(memory_size=32, num_envs=N_ENVS,
                                                   device=device),
                observation_space=env.observation_space, action_space=env.action_space,
                device=device, cfg=cfg)
    before = [p.detach().clone() for p in agent.policy.parameters()]
    trainer = SequentialTrainer(env=env, agents=agent, cfg=SequentialTrainerCfg(
        timesteps=256, headless=False, render_interval=64, disable_progressbar=True,
        close_environment_at_exit=False))
    trainer.train()
    data = agent.tracking_data
    assert len(data["Loss / Policy loss"]) == len(data["Loss / Value loss"]) == 256 // 32
    assert np.isfinite(data["Loss / Policy loss"]).all()
    assert np.isfinite(data["Loss / Value loss"]).all()
    assert any(not torch.equal(a, b)
               for a, b in zip(before, agent.policy.parameters(), strict=True))
    # the statistics of the ended episodes, tracked at every step from the first end on
    # (by step 60 at the latest)
    assert len(data["Reward / Total reward (max)"]) >= 256 - MAX_STEPS
    assert max(data["Episode / Total timesteps (max)"]) <= MAX_STEPS
    assert max(data["Reward / Total reward (max)"]) < 0.0
    env.close()
