"""TorchRL: ``GymEnv`` on the registered id and ``GymWrapper`` on the native vector env, with
``check_env_specs`` and rollouts across episode ends.

TorchRL takes a Gymnasium vector env in ``DISABLED`` autoreset (preferred: it resets the ended
sub-environments itself, through ``options["reset_mask"]``) or ``SAME_STEP``, and refuses
``NEXT_STEP``; it reads ``autoreset_mode`` as an attribute. Its info reader takes numpy
values: the vector env's infos (arrays over the sub-environments) are read as they are.
"""

from __future__ import annotations

import numpy as np
import pytest
from gymnasium.vector import AutoresetMode

import vrd_gym
from vrd_gym.envs import VRDLanderVectorEnv

pytest.importorskip("torchrl")
pytestmark = pytest.mark.optional

import torch  # noqa: E402
from torchrl.data import Composite, Unbounded  # noqa: E402
from torchrl.envs import GymEnv, GymWrapper  # noqa: E402
from torchrl.envs.libs.gym import default_info_dict_reader  # noqa: E402
from torchrl.envs.utils import check_env_specs  # noqa: E402

N_ENVS, MAX_STEPS = 3, 40


def test_gym_env_on_the_registered_id():
    """A single env by its id; each reward is minus the growth of running maxima (never
    positive)."""
    torch.manual_seed(0)  # the random actions of the rollout
    env = GymEnv(vrd_gym.ENV_ID, domain="table5")
    check_env_specs(env, seed=0)
    td = env.rollout(50)
    assert td.batch_size == torch.Size([50])
    assert td["observation"].shape == (50, 9) and td["action"].shape == (50, 2)
    assert torch.isfinite(td["next", "reward"]).all() and (td["next", "reward"] <= 0).all()
    env.close()


@pytest.mark.parametrize("mode", [AutoresetMode.DISABLED, AutoresetMode.SAME_STEP])
def test_gym_wrapper_on_the_native_vector_env(mode):
    """The specs check out; a rollout of 130 random steps crosses three episode ends per
    sub-environment; and in the disabled mode the metrics read from the info at each end give
    ``episode_return`` equal to the sum of the episode's rewards."""
    torch.manual_seed(0)
    native = VRDLanderVectorEnv(N_ENVS, max_episode_steps=MAX_STEPS, autoreset_mode=mode)
    env = GymWrapper(native)
    assert env.batch_size == torch.Size([N_ENVS])
    spec = Composite(episode_return=Unbounded((N_ENVS,), dtype=torch.float64),
                     shape=[N_ENVS])
    env.set_info_dict_reader(default_info_dict_reader(["episode_return"], spec=spec))
    check_env_specs(env, seed=0)
    td = env.rollout(130, break_when_any_done=False)
    assert td.batch_size == torch.Size([N_ENVS, 130])
    done = td["next", "done"].squeeze(-1)
    assert (done.sum(dim=1) == 130 // MAX_STEPS).all()
    rewards = td["next", "reward"].squeeze(-1).double()
    assert torch.isfinite(rewards).all()
    if mode is AutoresetMode.DISABLED:  # SAME_STEP: the metrics are under "final_info"
        returns = td["next", "episode_return"].squeeze(-1)
        for i in range(N_ENVS):
            ends = torch.nonzero(done[i]).flatten().tolist()
            for start, end in zip([-1, *ends], ends, strict=False):
                np.testing.assert_allclose(rewards[i, start + 1:end + 1].sum(),
                                           returns[i, end], rtol=1e-5)
    env.close()


def test_gym_wrapper_refuses_next_step_autoreset():
    native = VRDLanderVectorEnv(N_ENVS, autoreset_mode=AutoresetMode.NEXT_STEP)
    with pytest.raises(RuntimeError, match="SAME_STEP or DISABLED"):
        GymWrapper(native)
