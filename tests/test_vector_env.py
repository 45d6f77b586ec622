"""The native vector environment: equivalence with single environments, autoreset, no NaN."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_match import check_environments_match
from gymnasium.vector import AutoresetMode, SyncVectorEnv

import vrd_gym  # noqa: F401 - registers the environment
from vrd_gym import ENV_ID, SPRING_MODELS
from vrd_gym.envs import VRDLanderEnv, VRDLanderVectorEnv


def same(a, b) -> bool:
    """Bitwise equality of nested data, NaN equal to NaN (metrics such as bottom_out_time)."""
    if isinstance(a, dict):
        return isinstance(b, dict) and a.keys() == b.keys() and all(same(a[k], b[k]) for k in a)
    if isinstance(a, np.ndarray) and a.dtype == object:
        return a.shape == b.shape and all(same(x, y) for x, y in zip(a.flat, b.flat, strict=True))
    a, b = np.asarray(a), np.asarray(b)
    if a.dtype.kind == "f" or b.dtype.kind == "f":
        return a.shape == b.shape and a.dtype == b.dtype and np.array_equal(a, b, equal_nan=True)
    return a.shape == b.shape and a.dtype == b.dtype and np.array_equal(a, b)


KWARGS = dict(domain="table5", observe_params=True, sensor_noise=0.01, drop_height=(0.2, 0.7),
              max_episode_steps=150)


@pytest.mark.slow
@pytest.mark.parametrize(("parallel", "mode"), [
    (False, AutoresetMode.NEXT_STEP), (True, AutoresetMode.NEXT_STEP),
    (False, AutoresetMode.SAME_STEP), (False, AutoresetMode.DISABLED),
])
def test_bitwise_identical_to_single_environments(parallel, mode):
    """Every autoreset mode against SyncVectorEnv of single environments in the same mode (in
    the disabled one, the ended sub-environments reset by ``options["reset_mask"]`` at once,
    as SyncVectorEnv requires)."""
    n, seed = 5, 42
    native = gym.make_vec(ENV_ID, num_envs=n, parallel=parallel, autoreset_mode=mode, **KWARGS)
    assert isinstance(native.unwrapped, VRDLanderVectorEnv)
    # the single environments get the step limit as their own argument (gym.make would take
    # max_episode_steps for its TimeLimit wrapper, which truncates without the metrics)
    sync = SyncVectorEnv([lambda: VRDLanderEnv(**KWARGS) for _ in range(n)],
                         autoreset_mode=mode)
    assert native.single_observation_space == sync.single_observation_space
    obs_a, info_a = native.reset(seed=seed)
    obs_b, info_b = sync.reset(seed=seed)
    assert same(obs_a, obs_b) and same(info_a, info_b)
    rng = np.random.default_rng(0)
    endings = 0
    for step in range(700):
        actions = rng.uniform(-1.1, 1.1, (n, 2)).astype(np.float32)
        out_a = native.step(actions)
        out_b = sync.step(actions)
        for x, y in zip(out_a, out_b, strict=True):
            assert same(x, y), f"step {step}"
        done = out_a[2] | out_a[3]
        endings += int(np.sum(done))
        if mode is AutoresetMode.DISABLED and done.any():
            out_a = native.reset(options={"reset_mask": done.copy()})
            out_b = sync.reset(options={"reset_mask": done.copy()})
            assert same(out_a[0], out_b[0]) and same(out_a[1], out_b[1]), f"reset {step}"
    assert endings >= 2 * n  # several autoresets were compared, terminations and truncations
    assert native.autoreset_mode is sync.autoreset_mode is mode
    assert native.metadata["autoreset_mode"] is sync.metadata["autoreset_mode"] is mode


def test_equivalence_checked_by_gymnasium_env_match():
    """gymnasium.utils.env_match on sub-environment 0 (a NaN-free configuration)."""

    class First(gym.Env):
        """Sub-environment 0 of a one-lander vector environment, seen as a single one."""

        def __init__(self):
            self.venv = VRDLanderVectorEnv(1, max_episode_steps=None)
            self.observation_space = self.venv.single_observation_space
            self.action_space = self.venv.single_action_space

        def reset(self, *, seed=None, options=None):
            obs, _ = self.venv.reset(seed=seed, options=options)
            return obs[0], {}

        def step(self, action):
            obs, rew, term, trunc, _ = self.venv.step(action[None])
            return obs[0], float(rew[0]), bool(term[0]), bool(trunc[0]), {}

    class NoInfo(gym.Wrapper):
        def step(self, action):
            obs, r, term, trunc, _ = self.env.step(action)
            return obs, r, term, trunc, {}

    single = NoInfo(VRDLanderEnv(max_episode_steps=None))
    check_environments_match(First(), single, num_steps=600, seed=3, skip_render=True)


def test_next_step_autoreset_semantics():
    envs = VRDLanderVectorEnv(3, max_episode_steps=20)
    assert envs.metadata["autoreset_mode"] is AutoresetMode.NEXT_STEP
    envs.reset(seed=0)
    zeros = np.zeros((3, 2), np.float32)
    for _ in range(19):
        obs, rew, term, trunc, info = envs.step(zeros)
        assert info == {} and not trunc.any()
    obs, rew, term, trunc, info = envs.step(zeros)
    assert trunc.all() and not term.any()
    assert info["_peak_over_best"].all() and info["duration"] == pytest.approx([0.02] * 3)
    obs, rew, term, trunc, info = envs.step(np.full((3, 2), np.nan, np.float32))  # ignored
    first, _ = VRDLanderVectorEnv(3).reset(seed=0)
    np.testing.assert_array_equal(obs, first)
    assert not rew.any() and not term.any() and not trunc.any() and info == {}


def test_same_step_autoreset_semantics():
    envs = VRDLanderVectorEnv(2, max_episode_steps=10, autoreset_mode=AutoresetMode.SAME_STEP)
    assert envs.metadata["autoreset_mode"] is AutoresetMode.SAME_STEP
    first, _ = envs.reset(seed=1)
    for _ in range(9):
        envs.step(np.zeros((2, 2), np.float32))
    obs, rew, term, trunc, info = envs.step(np.zeros((2, 2), np.float32))
    assert trunc.all()
    np.testing.assert_array_equal(obs, first)  # nominal domain: the same first observation
    assert info["_final_obs"].all() and info["final_obs"][0].shape == (9,)
    assert info["final_info"]["duration"] == pytest.approx([0.01, 0.01])


def test_seeds_options_and_invalid_arguments():
    envs = VRDLanderVectorEnv(3, domain="table5")
    a, _ = envs.reset(seed=[5, 6, 7])
    b, _ = VRDLanderVectorEnv(3, domain="table5").reset(seed=5)
    np.testing.assert_array_equal(a, b)
    envs.reset(options={"lander_mass_kg": 1.25})
    assert all(p.lander_mass_kg == 1.25 for p in envs.params)
    with pytest.raises(ValueError, match="seed"):
        envs.reset(seed=[1, 2])
    with pytest.raises(ValueError, match="num_envs"):
        VRDLanderVectorEnv(0)
    with pytest.raises(ValueError, match="autoreset_mode"):
        VRDLanderVectorEnv(2, autoreset_mode="never")
    with pytest.raises(ValueError, match="c_max"):
        VRDLanderVectorEnv(2, c_max=-1.0)
    with pytest.raises(ValueError, match="actions"):
        envs.step(np.zeros((2, 2), np.float32))
    with pytest.raises(ValueError, match="finite"):
        envs.step(np.full((3, 2), np.inf, np.float32))


def test_no_non_finite_value_in_100k_steps_at_the_table5_extremes():
    """100k random-action steps with every parameter of Table 5 at one of its extremes."""
    extremes = {
        "lander_mass_kg": {"choices": [0.47, 1.88]},
        "gravity_m_s2": {"choices": [0.98, 11.77]},
        "ground_stiffness_N_per_m": {"choices": [2000.0, 8000.0]},
        "ground_friction": {"choices": [0.0, 0.6]},
        "drop_height_m": {"choices": [0.05, 1.0]},
    }
    n, steps = 64, 1600
    envs = VRDLanderVectorEnv(n, domain=extremes, observe_params=True, max_episode_steps=400)
    space = envs.observation_space
    envs.action_space.seed(0)
    obs, _ = envs.reset(seed=0)
    finished = 0
    for _ in range(steps):
        assert space.contains(obs)
        obs, rew, term, trunc, info = envs.step(envs.action_space.sample())
        assert np.all(np.isfinite(obs)) and np.all(np.isfinite(rew))
        if info:
            for key in ("peak_deceleration", "peak_over_best", "rebound_height", "energy_final"):
                values = info[key][info["_" + key]]
                assert np.all(np.isfinite(values)), key
            finished += int(info["_peak_deceleration"].sum())
    assert n * steps >= 100_000 and finished > n


@pytest.mark.parametrize("spring", SPRING_MODELS)
def test_every_spring_model_in_a_batch(spring):
    """Every spring model steps in a batch: each finished episode's rewards add up to its
    return, which is minus its weighted metrics."""
    envs = VRDLanderVectorEnv(16, spring=spring, domain="table5", max_episode_steps=300)
    envs.action_space.seed(1)
    envs.reset(seed=1)
    running = np.zeros(16)
    checked = 0
    for _ in range(600):
        obs, rew, term, trunc, info = envs.step(envs.action_space.sample())
        running += rew
        for i in np.flatnonzero(term | trunc):
            expected = -(info["peak_over_best"][i] + info["rebound_over_stroke"][i]
                         + float(info["bottomed_out"][i]) + 10.0 * float(info["crashed"][i]))
            assert math.isclose(running[i], expected, abs_tol=1e-9)
            running[i] = 0.0
            checked += 1
    assert checked >= 16 and all(p.spring_model == spring for p in envs.params)


def test_returns_equal_metrics_in_the_vector_env():
    envs = VRDLanderVectorEnv(8, domain="bodies", max_episode_steps=500, w_rebound=2.0)
    envs.action_space.seed(2)
    envs.reset(seed=2)
    running = np.zeros(8)
    checked = 0
    for _ in range(1500):
        obs, rew, term, trunc, info = envs.step(envs.action_space.sample())
        running += rew
        for i in np.flatnonzero(term | trunc):
            assert math.isclose(running[i], info["episode_return"][i], abs_tol=1e-9)
            expected = -(info["peak_over_best"][i] + 2.0 * info["rebound_over_stroke"][i]
                         + float(info["bottomed_out"][i]) + 10.0 * float(info["crashed"][i]))
            assert math.isclose(running[i], expected, abs_tol=1e-9)
            running[i] = 0.0
            checked += 1
    assert checked >= 8


def test_reset_mask_resets_only_the_masked_sub_environments():
    envs = VRDLanderVectorEnv(3, autoreset_mode=AutoresetMode.SAME_STEP, domain="table5")
    first, _ = envs.reset(seed=0)
    for _ in range(30):
        last, *_ = envs.step(np.zeros((3, 2), np.float32))
    before = list(envs.params)
    obs, _ = envs.reset(options={"reset_mask": np.array([True, False, False])})
    np.testing.assert_array_equal(obs[1:], last[1:])
    assert obs[0, 8] == 0.0 and envs.params[1:] == before[1:] and envs.params[0] != before[0]
    with pytest.raises(ValueError, match="reset_mask"):
        envs.reset(options={"reset_mask": np.array([1, 0, 0])})


def test_call_get_attr_and_set_attr_as_sync_vector_env():
    """call, get_attr and set_attr reach the sub-environments as SyncVectorEnv's do: the same
    values, frames and return types, and the same refusal of a wrong number of values."""
    n, kwargs = 3, dict(domain="table5", max_episode_steps=40)
    native = VRDLanderVectorEnv(n, render_mode="rgb_array", **kwargs)
    sync = SyncVectorEnv([lambda: VRDLanderEnv(render_mode="rgb_array", **kwargs)
                          for _ in range(n)])
    native.reset(seed=4)
    sync.reset(seed=4)
    actions = np.random.default_rng(1).uniform(-1, 1, (n, 2))
    for _ in range(12):
        native.step(actions)
        sync.step(actions)
    frames = native.call("render")
    assert type(frames) is tuple and len(frames) == n
    assert same(frames, sync.call("render")) and same(frames, native.render())
    for name in ("params", "action_space", "observation_space", "render_mode"):
        got = native.get_attr(name)
        assert type(got) is tuple and got == sync.get_attr(name), name
    assert [repr(c) for c in native.get_attr("config")] == [repr(c) for c in
                                                            sync.get_attr("config")]
    assert same(native.get_attr("state"), sync.get_attr("state"))
    infos = native.call("episode_info")
    assert type(infos) is tuple and len(infos) == n
    assert all(same(a, b) for a, b in zip(infos, sync.call("episode_info"), strict=True))
    draws = [rng.bit_generator.state for rng in native.get_attr("np_random")]
    assert draws == [rng.bit_generator.state for rng in sync.get_attr("np_random")]

    # attributes of their own, one value each or one for all; the spaces and state are not set
    for envs in (native, sync):
        envs.set_attr("label", ["a", "b", "c"])
        assert envs.get_attr("label") == ("a", "b", "c")
        envs.set_attr("label", "z")
        assert envs.call("label") == ("z",) * n
        envs.set_attr("params", list(reversed(envs.get_attr("params"))))
        with pytest.raises(ValueError, match="Values must be a list or tuple with length"):
            envs.set_attr("label", [1, 2])
        with pytest.raises(AttributeError):
            envs.get_attr("no_such_attribute")
    assert native.get_attr("params") == sync.get_attr("params")
    seeded = [np.random.default_rng(k) for k in range(n)]
    native.set_attr("np_random", seeded)
    assert native.get_attr("np_random") == tuple(seeded)
    native.set_attr("render_mode", None)  # a shared setting: one value for all
    assert native.render_mode is None
    with pytest.warns(UserWarning, match="without specifying any render mode"):
        assert native.call("render") == (None,) * n
    with pytest.raises(ValueError, match="render_mode.*one value for all"):
        native.set_attr("render_mode", ["rgb_array", None, None])
    with pytest.raises(AttributeError, match="state"):
        native.set_attr("state", np.zeros(4))
    with pytest.raises(AttributeError, match=r"envs\.reset"):
        native.call("reset")  # the vector environment's own, not a sub-environment's


@pytest.mark.parametrize("mode", [AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP,
                                  AutoresetMode.DISABLED])
def test_autoreset_mode_is_metadata_and_a_read_only_attribute(mode):
    envs = gym.make_vec(ENV_ID, num_envs=2, autoreset_mode=mode.value)
    assert envs.autoreset_mode is mode and envs.metadata["autoreset_mode"] is mode
    with pytest.raises(AttributeError):
        envs.autoreset_mode = AutoresetMode.NEXT_STEP


@pytest.mark.parametrize(("actions", "problem"), [
    (np.zeros((2, 3)), r"shape \(2, 3\)"),
    (np.zeros(6), r"shape \(6,\)"),
    (np.zeros((3, 2, 1)), r"shape \(3, 2, 1\)"),
    (np.zeros((3, 2), complex), "dtype complex128"),
    (np.zeros((3, 2), bool), "dtype bool"),
    (np.full((3, 2), "a"), "dtype <U1"),
    ([[0.0, 0.0], [0.0]], "not a rectangular array"),
])
def test_a_wrong_action_batch_is_refused_never_reshaped_or_cast(actions, problem):
    envs = VRDLanderVectorEnv(3)
    envs.reset(seed=0)
    with pytest.raises(ValueError, match=r"^actions must be a real array of shape \(3, 2\) "
                                         rf"\(float32 or float64\); got .*{problem}") as err:
        envs.step(actions)
    assert "\n" not in str(err.value)


def test_action_batches_that_are_accepted():
    """Lists, integers, float32 and strided views of a (3, 2) batch give the same step."""
    base = np.array([[0.5, -0.2], [0.0, 1.0], [-1.0, 0.3]])
    wide = np.zeros((3, 4))
    wide[:, ::2] = base  # a strided (3, 2) view
    outs = []
    for actions in (base, base.astype(np.float32).astype(np.float64), base.tolist(),
                    wide[:, ::2], np.asfortranarray(base)):
        envs = VRDLanderVectorEnv(3)
        envs.reset(seed=0)
        outs.append(envs.step(actions))
    for out in outs[1:]:
        assert all(same(x, y) for x, y in zip(outs[0], out, strict=True))
    envs = VRDLanderVectorEnv(3)
    envs.reset(seed=0)
    obs, rew, *_ = envs.step(np.zeros((3, 2), np.int64))
    assert obs.shape == (3, 9) and np.isfinite(rew).all()
