"""RLlib on the lander (vrd_gym.rllib): the registered creator gives the single and the native
vector environment, and RLlib PPO trains on them for a couple of iterations.

RLlib pins its own Gymnasium, so these tests run in the environment that has it: ``make test``
runs them in ``.venv-rllib`` after the main suite (elsewhere they are skipped)."""

from __future__ import annotations

import math
import re
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

pytest.importorskip("ray.rllib", reason="RLlib is not installed here (see .venv-rllib)")

from vrd_gym import ENV_ID  # noqa: E402
from vrd_gym.envs import VRDLanderEnv, VRDLanderVectorEnv  # noqa: E402
from vrd_gym.rllib import ENV_NAME, env_creator, register  # noqa: E402

pytestmark = [pytest.mark.optional, pytest.mark.training]

ROOT = Path(__file__).resolve().parents[2]
#: A short episode (a decision every 4 ms: at most 375 steps) so that some end in the test.
ENV_CONFIG = {"domain": "table5", "ctrl_dt": 0.004}


def test_the_creator_gives_the_single_and_the_native_vector_environment():
    single = env_creator(ENV_CONFIG)
    assert isinstance(single.unwrapped, VRDLanderEnv) and single.spec.id == ENV_ID
    assert single.unwrapped.config.ctrl_dt == 0.004
    vec = env_creator({**ENV_CONFIG, "num_envs": 3})
    assert isinstance(vec, VRDLanderVectorEnv) and vec.num_envs == 3
    assert vec.metadata["autoreset_mode"] is gym.vector.AutoresetMode.NEXT_STEP
    obs, _ = vec.reset(seed=5)
    obs1, _ = single.reset(seed=6)  # sub-environment 1 of a vector env seeded 5 is seed 6
    np.testing.assert_array_equal(obs[1], obs1)
    obs, rew, term, trunc, info = vec.step(np.zeros((3, 2)))
    assert obs.shape == (3, 9) and rew.shape == (3,) and np.isfinite(rew).all()
    vec.close()
    single.close()


def test_ppo_trains_for_two_iterations(ray_session):
    from ray.rllib.algorithms.ppo import PPOConfig  # noqa: PLC0415 (heavy: this test only)

    assert register() == ENV_NAME == ENV_ID
    for mode, runners in (("vector_entry_point", 0), ("sync", 1)):
        config = (PPOConfig()
                  .environment(ENV_NAME, env_config=ENV_CONFIG)
                  .env_runners(num_env_runners=runners, num_envs_per_env_runner=4,
                               gym_env_vectorize_mode=mode)
                  .training(train_batch_size_per_learner=1024, minibatch_size=256,
                            num_epochs=2)
                  .debugging(seed=0))
        algo = config.build_algo()
        try:
            results = [algo.train() for _ in range(2)]
        finally:
            algo.stop()
        last = results[-1]
        runs = last["env_runners"]
        assert runs["num_env_steps_sampled_lifetime"] >= 2048, mode
        assert runs["num_episodes_lifetime"] > 0, mode  # (4 landers x 512 steps > 375)
        assert math.isfinite(runs["episode_return_mean"]) and runs["episode_return_mean"] < 0
        learner = last["learners"]["default_policy"]
        assert all(math.isfinite(learner[k]) for k in ("total_loss", "vf_loss", "entropy"))


def test_the_example_runs(ray_session, tmp_path, capsys):
    sys.path.insert(0, str(ROOT))
    from experiments import rllib_ppo  # noqa: PLC0415 (after the root is on sys.path)

    assert rllib_ppo.main(["--iterations", "1", "--num-envs", "4", "--train-batch", "512",
                           "--checkpoint", str(tmp_path / "ppo")]) == 0
    out = capsys.readouterr().out
    found = re.search(r"iteration 1: return (\S+) .* steps sampled (\d+)", out)
    assert found and int(found.group(2)) >= 512, out
    assert (tmp_path / "ppo").is_dir()
