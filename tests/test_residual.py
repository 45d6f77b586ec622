"""Residual policies: the arithmetic, the per-row restart of a law, and the three places the
residual runs (the policy, the batched training wrapper, the single-environment wrapper) giving
the same landings."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

from vrd_gym import ENV_ID
from vrd_gym.envs import EnvConfig, VRDLanderVectorEnv
from vrd_gym.envs.planar import PlanarEnvConfig
from vrd_gym.envs.planar.vector import VRDPlanarLanderVectorEnv
from vrd_gym.policies import (
    ConstantForce,
    ConstantPolicy,
    Policy,
    ResidualPolicy,
    ResidualWrapper,
    make_policy,
    rollout,
)
from vrd_gym.policies.residual import (
    correction_observation,
    make_base,
    parameter_correction,
    residual_action,
    residual_scale,
    residual_vec_env,
)
from vrd_gym.sb3 import make_vec_env

CONFIG = EnvConfig(domain="table5", drop_height=(0.1, 1.0))


class Correction(Policy):
    """A correction that depends on the observation (and, with ``observe_base``, on the law's
    action), so that the three implementations must feed it the same inputs."""

    name, kind = "test-correction", "agent"

    def __init__(self, dim: int = 9):
        self.dim = dim
        self.seen: list[np.ndarray] = []

    def act(self, obs: np.ndarray) -> np.ndarray:
        o = np.atleast_2d(np.asarray(obs, dtype=np.float64))
        assert o.shape[-1] == self.dim
        self.seen.append(o.copy())
        u = np.stack([np.tanh(3.0 * o[:, 1] + o[:, 2]), np.sin(o[:, 0])], axis=-1)
        if self.dim > 9:
            u[:, 0] += 0.3 * o[:, 9]
        return u[0] if np.ndim(obs) == 1 else u


def test_the_residual_arithmetic():
    s = residual_scale([0.5, 2.0], 2)
    a = residual_action([[0.9, -1.0], [-1.0, 1.0]], [[1.0, 0.8], [-3.0, -1.0]], s)
    np.testing.assert_allclose(a, [[1.0, 0.6], [-1.0, -1.0]])  # bounded, then clipped
    np.testing.assert_array_equal(residual_scale(0.3, 2), [0.3, 0.3])
    for bad in (-0.1, [1.0, 2.0, 3.0], float("nan")):
        with pytest.raises(ValueError, match="scale"):
            residual_scale(bad, 2)
    seen = correction_observation(np.zeros((3, 9), np.float32), np.ones((3, 2)))
    assert seen.shape == (3, 11) and seen.dtype == np.float32 and seen[0, -1] == 1.0


def test_a_deadband_drops_the_small_corrections_and_keeps_the_large_ones():
    s = residual_scale([0.5, 1.0], 2)
    a = residual_action([[0.0, 0.0], [0.0, 0.0]], [[0.2, 0.5], [0.6, -0.05]], s, deadband=0.2)
    np.testing.assert_allclose(a, [[0.0, 0.5], [0.3, 0.0]])  # |0.1| and |-0.05| dropped
    np.testing.assert_allclose(parameter_correction([[0.1], [-0.8]], residual_scale(0.75, 1),
                                                    deadband=0.1), [[0.0], [-0.6]])
    with pytest.raises(ValueError, match="deadband"):
        ResidualPolicy(make_policy("constant-force"), ConstantPolicy([0.0]), [0.75],
                       mode="parameter", deadband=-0.1)
    # a mass correction inside the band is the law itself, landing by landing
    law = make_policy("constant-force")
    banded = ResidualPolicy(make_policy("constant-force"), ConstantPolicy([0.2]), [0.75],
                            mode="parameter", deadband=0.16)
    assert np.array_equal(rollout(law, CONFIG, n_episodes=6, seed=3).returns,
                          rollout(banded, CONFIG, n_episodes=6, seed=3).returns)
    outside = ResidualPolicy(make_policy("constant-force"), ConstantPolicy([0.2]), [0.75],
                             mode="parameter", deadband=0.14)
    assert not np.array_equal(rollout(law, CONFIG, n_episodes=6, seed=3).returns,
                              rollout(outside, CONFIG, n_episodes=6, seed=3).returns)


def test_a_zero_correction_is_the_law_itself():
    law = make_policy("constant-force")
    residual = ResidualPolicy(make_policy("constant-force"), ConstantPolicy([0.0, 0.0]),
                              [1.0, 2.0], name="zero")
    a = rollout(law, CONFIG, n_episodes=12, seed=5, record_actions=True)
    b = rollout(residual, CONFIG, n_episodes=12, seed=5, record_actions=True)
    np.testing.assert_array_equal(a.returns, b.returns)
    np.testing.assert_array_equal(a.actions, b.actions)
    assert residual.kind == "agent" and residual.env_overrides == law.env_overrides


def test_settings_that_disagree_and_bases_that_cannot_restart_rows():
    class Linear(ConstantPolicy):
        @property
        def env_overrides(self):
            return {"spring": "linear"}

    with pytest.raises(ValueError, match="spring"):
        ResidualPolicy(make_policy("constant-force"), Linear([0.0, 0.0]), 1.0)
    with pytest.raises(ValueError, match="reset_rows"):
        make_base(ConstantPolicy([0.0, 0.0]))
    with pytest.raises(ValueError, match="cannot import"):
        make_base("vrd_gym.policies.heuristics:NoSuchLaw")
    with pytest.raises(ValueError, match="spring"):
        ResidualWrapper(gym.make(ENV_ID, spring="linear"))


def test_a_law_restarts_single_rows_as_a_fresh_one():
    """Row 1 restarted half-way behaves as a new controller on that episode's observations."""
    config = EnvConfig(domain="table5")
    run = rollout(make_policy("constant-force"), config, n_episodes=3, seed=11, record=True,
                  record_actions=True)
    venv = VRDLanderVectorEnv(3, config=config.replace(**ConstantForce().env_overrides))
    obs, _ = venv.reset(seed=11)
    law = ConstantForce()
    law.reset(3)
    for _ in range(7):  # some steps of another episode in row 1 first
        law.act(obs + np.float32(0.01))
    law.reset_rows([1])
    first = law.act(obs)
    np.testing.assert_array_equal(first[1], run.actions[1, 0])
    with pytest.raises(ValueError, match="rows"):
        law.reset_rows([3])
    venv.close()


@pytest.mark.slow
@pytest.mark.optional
def test_the_training_wrapper_gives_the_policys_landings():
    """A batched training environment commanded through the residual, sub-environments
    resetting one by one, gives every episode the return ResidualPolicy gives that landing."""
    pytest.importorskip("stable_baselines3")

    for observe_base in (False, True):
        n = 4
        venv = residual_vec_env(make_vec_env(n, seed=100, config=CONFIG), scale=[0.7, 2.0],
                                observe_base=observe_base)
        corr = Correction(11 if observe_base else 9)
        obs = venv.reset()
        params = list(venv.get_attr("params"))
        episodes: list[tuple[object, float]] = []
        returns = np.zeros(n)
        while len(episodes) < 2 * n:
            obs, rew, dones, infos = venv.step(corr.act(obs))
            returns += rew
            for i in np.flatnonzero(dones):
                episodes.append((params[i], float(infos[i]["episode_return"])))
                assert infos[i]["terminal_observation"].shape == obs.shape[1:]
                returns[i] = 0.0
            if dones.any():
                now = venv.get_attr("params")
                for i in np.flatnonzero(dones):
                    params[i] = now[i]
        venv.close()
        policy = ResidualPolicy(make_policy("constant-force"), Correction(corr.dim), [0.7, 2.0],
                                observe_base=observe_base)
        again = rollout(policy, CONFIG, params=[p for p, _ in episodes])
        np.testing.assert_allclose(again.returns, [r for _, r in episodes], rtol=0, atol=1e-9)


def test_the_single_environment_wrapper_gives_the_policys_landing():
    env = ResidualWrapper(gym.make(ENV_ID, config=CONFIG), scale=[0.7, 2.0], observe_base=True)
    assert env.observation_space.shape == (11,)
    corr = Correction(11)
    obs, _ = env.reset(seed=3)
    while True:
        obs, _, term, trunc, info = env.step(corr.act(obs))
        if term or trunc:
            break
    policy = ResidualPolicy(make_policy("constant-force"), Correction(11), [0.7, 2.0],
                            observe_base=True)
    again = rollout(policy, CONFIG, n_episodes=1, seed=3)
    assert again.returns[0] == pytest.approx(info["episode_return"], abs=1e-9)


@pytest.mark.parametrize("name", ["planar-constant-force", "planar-levelling"])
def test_a_planar_law_restarts_one_row_as_a_new_controller(name):
    """reset_rows on the planar laws (a residual's base in a training batch): the restarted
    row acts as a fresh controller does on the same observations, the other row goes on."""

    venv = VRDPlanarLanderVectorEnv(2, config=PlanarEnvConfig(domain="slopes"))
    o, _ = venv.reset(seed=3)
    driver = make_policy(name)
    driver.reset(2)
    obs = []
    for _ in range(300):  # through the touchdowns: the latches set
        obs.append(o)
        o, *_ = venv.step(driver.act(o))
    venv.close()
    law, fresh = make_policy(name), make_policy(name)
    law.reset(2)
    for o in obs[:150]:
        law.act(o)
    assert law.latched.any() or law.compressed.any()  # there is state to forget
    law.reset_rows([1])
    fresh.reset(2)
    for o in obs[150:]:
        np.testing.assert_array_equal(law.act(o)[1], fresh.act(np.stack([o[1], o[1]]))[1])
    with pytest.raises(ValueError, match="rows"):
        law.reset_rows([2])
