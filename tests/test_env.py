"""The single-lander environment: API conformance, rewards, domains, arguments."""

from __future__ import annotations

import doctest
import math
import subprocess
import sys
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import vrd_gym
from vrd_gym import ENV_ID, SPRING_MODELS, LanderParams
from vrd_gym.envs import TABLE5_RANGES, VRDLanderEnv
from vrd_gym.envs._config import DEFAULT_MAX_EPISODE_STEPS
from vrd_gym.envs.render import display_available
from vrd_gym.physics.metrics import DropMetrics

METRICS = list(DropMetrics.__dataclass_fields__)


def run_episode(env, policy, seed=None, options=None):
    """Steps until the end; returns (rewards, last info, steps)."""
    obs, _ = env.reset(seed=seed, options=options)
    rewards = []
    while True:
        obs, r, term, trunc, info = env.step(policy(obs))
        rewards.append(r)
        if term or trunc:
            return rewards, info, term, trunc


# ------------------------------------------------------------------------ registration --
def test_make_registered_id_and_spec():
    env = gym.make(ENV_ID)
    assert isinstance(env.unwrapped, VRDLanderEnv)
    assert env.spec.max_episode_steps == 1500
    assert env.spec.vector_entry_point == "vrd_gym.envs.vector:VRDLanderVectorEnv"
    obs, info = env.reset(seed=0)
    assert obs.dtype == np.float32 and obs.shape == (9,) and info == {}
    env.close()


def test_make_with_module_prefix_in_a_fresh_process():
    code = (
        "import sys, gymnasium as gym\n"
        "env = gym.make('vrd_gym:vrd_gym/VRDLander-v0')\n"
        "obs, _ = env.reset(seed=0)\n"
        "out = env.step(env.action_space.sample())\n"
        "assert 'vrd_gym' in sys.modules and obs.shape == (9,)\n"
        "assert 'stable_baselines3' not in sys.modules and 'torch' not in sys.modules\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True, timeout=120)


def test_the_module_imports_without_stable_baselines3():
    code = (
        "import sys\n"
        "import vrd_gym.sb3\n"
        "assert 'stable_baselines3' not in sys.modules and 'torch' not in sys.modules\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True, timeout=120)


def test_the_adapter_is_an_attribute_of_the_package_imported_on_use():
    """``vrd_gym.sb3.make_vec_env`` after a plain ``import vrd_gym``; importing the package
    imports neither the adapter nor stable-baselines3 nor torch."""
    code = (
        "import sys, vrd_gym\n"
        "assert 'vrd_gym.sb3' not in sys.modules and 'vrd_gym.policies' not in sys.modules\n"
        "assert callable(vrd_gym.sb3.make_vec_env) and vrd_gym.policies.rollout\n"
        "assert 'stable_baselines3' not in sys.modules and 'torch' not in sys.modules\n"
        "try:\n"
        "    vrd_gym.no_such_room\n"
        "except AttributeError as err:\n"
        "    assert 'no_such_room' in str(err)\n"
        "else:\n"
        "    raise AssertionError('no AttributeError')\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True, timeout=120)


# ------------------------------------------------------------------------ conformance --
@pytest.mark.parametrize(
    "kwargs",
    [
        {},
        {"action_mode": "damping"},
        {"action_mode": "ratchet"},
        {"observe_params": True, "domain": "table5"},
        {"sensor_noise": 0.05, "domain": "bodies"},
        {"render_mode": "rgb_array"},
    ],
)
def test_gymnasium_check_env_warnings_as_errors(kwargs):
    env = gym.make(ENV_ID, **kwargs)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        # the human-mode render check needs a display; rgb_array is checked in test_render
        check_env(env.unwrapped, skip_render_check=not display_available())
    env.close()


def test_registered_limit_matches_the_env_default():
    assert gym.spec(ENV_ID).max_episode_steps == DEFAULT_MAX_EPISODE_STEPS
    assert VRDLanderEnv().config.max_episode_steps == DEFAULT_MAX_EPISODE_STEPS


def test_docstring_examples_run():
    finder = doctest.DocTestFinder()
    runner = doctest.DocTestRunner(optionflags=doctest.ELLIPSIS)
    for test in finder.find(VRDLanderEnv, "VRDLanderEnv", globs={}):
        runner.run(test)
    assert runner.failures == 0 and runner.tries >= 4


def test_docstring_follows_cartpole_sections():
    doc = VRDLanderEnv.__doc__
    sections = ["## Description", "## Action Space", "## Observation Space", "## Rewards",
                "## Starting State", "## Episode End", "## Arguments",
                "## Vectorized environment", "## Version History"]
    positions = [doc.index(s) for s in sections]
    assert positions == sorted(positions)
    assert "| Num | Observation" in doc and "| Parameter" in doc


# ------------------------------------------------------------------------------ reward --
@pytest.mark.parametrize(
    "kwargs",
    [
        {},
        {"domain": "table5", "action_mode": "damping"},
        {"domain": "bodies", "action_mode": "ratchet", "max_episode_steps": 400},
        {"w_peak": 0.7, "w_rebound": 2.5, "w_bottom": 3.0, "w_crash": 4.0, "domain": "table5",
         "drop_height": (0.2, 0.9)},
        {"touchdown_velocity": (6.0, 10.0), "domain": {"lander_mass_kg": (1.0, 1.88)}},
    ],
)
def test_return_equals_the_weighted_metrics(kwargs):
    env = VRDLanderEnv(**kwargs)
    cfg = env.config
    w = (cfg.weights["w_peak"], cfg.weights["w_rebound"], cfg.weights["w_bottom"],
         cfg.weights["w_crash"])
    rng = np.random.default_rng(7)
    for episode in range(6):
        rewards, info, term, trunc = run_episode(
            env, lambda o: rng.uniform(-1.2, 1.2, 2).astype(np.float32), seed=episode
        )
        for name in METRICS:
            assert name in info
        stroke = env.params.available_stroke_m
        expected = -(
            w[0] * info["peak_over_best"]
            + w[1] * info["rebound_height"] / stroke
            + w[2] * float(info["bottomed_out"])
            + w[3] * float(info["crashed"])
        )
        assert math.fsum(rewards) == pytest.approx(expected, abs=1e-9)
        assert info["episode_return"] == pytest.approx(expected, abs=1e-12)
        assert info["peak_over_best"] == pytest.approx(
            info["peak_deceleration"] / info["best_possible_deceleration"], rel=1e-15
        )
        # the normaliser is the drop's, never the policy's
        assert info["best_possible_deceleration"] == pytest.approx(
            env.params.touchdown_speed_m_s**2 / (2 * stroke), rel=1e-12
        )
        assert term != trunc


def test_a_damped_ratcheted_landing_beats_the_passive_one_and_settles():
    env = VRDLanderEnv()
    passive, p_info, *_ = run_episode(env, lambda o: np.array([-1.0, -1.0], np.float32), seed=0)
    active, a_info, term, _ = run_episode(env, lambda o: np.array([0.0, 1.0], np.float32), seed=0)
    assert p_info["bottomed_out"] and not a_info["bottomed_out"]
    assert sum(active) > sum(passive) + 1.0
    assert term and a_info["settled"] and a_info["is_success"]


def test_crash_terminates_with_the_crash_penalty():
    env = VRDLanderEnv(touchdown_velocity=8.0, domain={"lander_mass_kg": 1.88}, w_crash=10.0)
    rewards, info, term, trunc = run_episode(env, lambda o: np.array([-1, 1], np.float32), seed=0)
    assert term and not trunc and info["crashed"] and not info["settled"]
    assert sum(rewards) < -10.0


def test_truncation_carries_the_metrics():
    env = gym.make(ENV_ID, max_episode_steps=30)  # the wrapper's limit only ...
    _, info, _, trunc = run_episode(env, lambda o: np.zeros(2, np.float32), seed=0)
    # ... cuts the episode without the metrics (documented); rl-zoo3's patch of TimeLimit, once
    # imported (the training tests do), adds its own "TimeLimit.truncated"
    assert trunc and {k for k in info if k != "TimeLimit.truncated"} == set()
    env = VRDLanderEnv(max_episode_steps=30)
    rewards, info, term, trunc = run_episode(env, lambda o: np.zeros(2, np.float32), seed=0)
    assert trunc and not term and len(rewards) == 30
    assert info["duration"] == pytest.approx(0.03)
    assert not info["settled"]


# ------------------------------------------------------------------------ determinism --
def test_seeded_determinism_with_noise_and_a_random_domain():
    kwargs = dict(domain="table5", sensor_noise=0.02, observe_params=True)
    runs = []
    for _ in range(2):
        env = VRDLanderEnv(**kwargs)
        env.action_space.seed(3)
        obs, _ = env.reset(seed=11)
        trace = [obs]
        for _ in range(300):
            obs, r, term, trunc, info = env.step(env.action_space.sample())
            trace.append(np.append(obs, r))
            if term or trunc:
                trace.append(env.reset()[0])
        runs.append(np.concatenate(trace))
    np.testing.assert_array_equal(runs[0], runs[1])
    other = VRDLanderEnv(**kwargs)
    assert not np.array_equal(other.reset(seed=12)[0], runs[0][:14])


# ------------------------------------------------------------------- reset options --
def test_reset_options_fix_parameters_for_one_episode():
    env = VRDLanderEnv(domain="table5")
    env.reset(seed=0, options={"lander_mass_kg": 1.5, "gravity_m_s2": "mars"})
    assert env.params.lander_mass_kg == 1.5 and env.params.gravity_m_s2 == 3.721
    env.reset()
    assert env.params.lander_mass_kg != 1.5
    lo, hi = TABLE5_RANGES["lander_mass_kg"]
    assert lo <= env.params.lander_mass_kg <= hi
    given = LanderParams(drop_height_m=0.3, spring_model="linear")
    env.reset(options={"params": given})
    assert env.params is given
    env.reset(options={"drop_height_m": (0.2, 0.25)})
    assert 0.2 <= env.params.drop_height_m <= 0.25
    env.reset(options={"touchdown_velocity_m_s": 2.0})
    assert env.params.touchdown_speed_m_s == 2.0
    with pytest.raises(ValueError, match="lander_mass"):
        env.reset(options={"lander_mass": 1.0})
    with pytest.raises(ValueError, match="lander_mass_kg"):
        env.reset(options={"lander_mass_kg": -1.0})
    with pytest.raises(ValueError, match="params"):
        env.reset(options={"params": {"lander_mass_kg": 1.0}})


def test_the_domain_draws_do_not_depend_on_the_options():
    a, b = VRDLanderEnv(domain="table5"), VRDLanderEnv(domain="table5")
    a.reset(seed=5)
    b.reset(seed=5, options={"ground_friction": 0.1})
    a.reset()
    b.reset()
    assert a.params == b.params


# ------------------------------------------------------------------------ action modes --
def test_action_modes_ignore_the_unused_component():
    rng = np.random.default_rng(0)
    actions = rng.uniform(-1, 1, (200, 2)).astype(np.float32)

    def trace(mode, transform):
        env = VRDLanderEnv(action_mode=mode)
        env.reset(seed=0)
        out = []
        for a in actions:
            obs, r, term, trunc, _ = env.step(transform(a))
            out.append(np.append(obs, r))
            if term or trunc:
                break
        return np.array(out)

    damping = trace("damping", lambda a: a)
    assert np.all(damping[:, 6] == 0.0)  # the ratchet never engages
    np.testing.assert_array_equal(damping, trace("damping", lambda a: np.array([a[0], 1.0],
                                                                              np.float32)))
    ratchet = trace("ratchet", lambda a: a)
    assert np.all(ratchet[:, 7] == 0.0)  # the damper holds c_min = 0
    np.testing.assert_array_equal(ratchet, trace("ratchet", lambda a: np.array([-0.3, a[1]],
                                                                              np.float32)))
    both = trace("damping+ratchet", lambda a: a)
    assert set(np.unique(both[:, 6])) == {0.0, 1.0}
    np.testing.assert_allclose(both[:, 7], (actions[: len(both), 0] + 1) / 2, rtol=1e-6)


def test_actions_outside_the_space_are_clipped_and_bad_ones_rejected():
    a, b = VRDLanderEnv(), VRDLanderEnv()
    a.reset(seed=0)
    b.reset(seed=0)
    for _ in range(50):
        oa = a.step(np.array([7.0, 3.0], np.float32))
        ob = b.step(np.array([1.0, 0.5], np.float32))
        np.testing.assert_array_equal(oa[0], ob[0])
        assert oa[1] == ob[1]
    b.step([0.5, -1.0])  # a list and float64 are accepted
    b.step(np.array([0.5, -1.0]))
    with pytest.raises(ValueError, match="finite"):
        b.step(np.array([np.nan, 0.0], np.float32))
    with pytest.raises(ValueError, match="shape"):
        b.step(np.zeros(3, np.float32))
    b.step(np.zeros(2, np.float32))  # still usable after a rejected action


# ------------------------------------------------------------------- springs, domains --
@pytest.mark.parametrize("spring", SPRING_MODELS)
@pytest.mark.parametrize("damped", [True, False])
def test_every_spring_model(spring, damped):
    env = VRDLanderEnv(spring=spring, damped=damped)
    rng = np.random.default_rng(1)
    rewards, info, *_ = run_episode(env, lambda o: rng.uniform(-1, 1, 2).astype(np.float32),
                                    seed=0)
    assert env.params.spring_model == spring and env.params.damped is damped
    assert all(math.isfinite(r) for r in rewards)
    assert info["energy_balance_error"] < 0.05 * info["energy_initial"]


@pytest.mark.parametrize("domain", ["nominal", "table5", "bodies"])
def test_named_domains_draw_within_their_ranges(domain):
    env = VRDLanderEnv(domain=domain)
    env.reset(seed=0)
    seen = set()
    for _ in range(40):
        env.reset()
        p = env.params
        seen.add(p.gravity_m_s2)
        if domain == "table5":
            for name, (lo, hi) in TABLE5_RANGES.items():
                assert lo <= getattr(p, name) <= hi
        elif domain == "bodies":
            assert p.gravity_m_s2 in vrd_gym.GRAVITY_PRESETS.values()
        else:
            assert p == LanderParams()
    if domain == "nominal":
        assert seen == {9.81}
    else:
        assert len(seen) > 3


def test_a_mapping_domain_with_values_ranges_and_choices():
    env = VRDLanderEnv(domain={"lander_mass_kg": [0.6, 0.7],  # a list of two is a range
                               "gravity_m_s2": {"choices": ["moon", 5.0]},
                               "ground_friction": 0.3}, drop_height=(0.1, 0.2))
    env.reset(seed=0)
    for _ in range(20):
        env.reset()
        p = env.params
        assert 0.6 <= p.lander_mass_kg <= 0.7 and p.gravity_m_s2 in (1.62, 5.0)
        assert p.ground_friction == 0.3 and 0.1 <= p.drop_height_m <= 0.2


def test_observations_stay_within_the_space():
    env = VRDLanderEnv(domain="table5", observe_params=True, sensor_noise=0.5,
                       drop_height=(0.05, 2.0))
    space = env.observation_space
    env.action_space.seed(0)
    obs, _ = env.reset(seed=0)
    for _ in range(4000):
        assert space.contains(obs)
        obs, r, term, trunc, _ = env.step(env.action_space.sample())
        if term or trunc:
            obs, _ = env.reset()


# --------------------------------------------------------------- invalid arguments --
@pytest.mark.parametrize(
    "kwargs, name",
    [
        ({"action_mode": "thrust"}, "action_mode"),
        ({"spring": "coil"}, "spring"),
        ({"damped": "yes"}, "damped"),
        ({"domain": "jupiter"}, "domain"),
        ({"domain": {"mass": 1.0}}, "mass"),
        ({"domain": {"lander_mass_kg": (2.0, 1.0)}}, "lander_mass_kg"),
        ({"domain": {"lander_mass_kg": (-1.0, 1.0)}}, "lander_mass_kg"),
        ({"domain": {"gravity_m_s2": "pluto"}}, "gravity"),
        ({"domain": {"ground_friction": [0.1, 0.2, 0.3]}}, "choices"),
        ({"domain": {"ground_friction": {"choices": []}}}, "choices"),
        ({"drop_height": -0.1}, "drop_height"),
        ({"drop_height": (0.5, 0.1)}, "drop_height"),
        ({"drop_height": 0.5, "touchdown_velocity": 2.0}, "touchdown_velocity"),
        ({"touchdown_velocity": "fast"}, "touchdown_velocity"),
        ({"params": {"lander_mass_kg": 1.0}}, "params"),
        ({"c_min": -0.1}, "c_min"),
        ({"c_max": 0.0}, "c_max"),
        ({"c_min": 0.3, "c_max": 0.2}, "c_max"),
        ({"ctrl_dt": 0.0}, "ctrl_dt"),
        ({"ctrl_dt": 1.5e-4, "sim_dt": 1e-4}, "ctrl_dt"),
        ({"sim_dt": 0.1}, "sim_dt"),
        ({"w_peak": float("nan")}, "w_peak"),
        ({"w_crash": "big"}, "w_crash"),
        ({"observe_params": 1}, "observe_params"),
        ({"sensor_noise": -0.1}, "sensor_noise"),
        ({"sensor_noise": [0.1, 0.2]}, "sensor_noise"),
        ({"settle_time": -1.0}, "settle_time"),
        ({"settle_energy_fraction": -1.0}, "settle_energy_fraction"),
        ({"settle_clearance": float("inf")}, "settle_clearance"),
        ({"max_episode_steps": 0}, "max_episode_steps"),
        ({"render_mode": "ansi"}, "render_mode"),
    ],
)
def test_invalid_arguments_raise_value_error_naming_them(kwargs, name):
    with pytest.raises(ValueError, match=name):
        VRDLanderEnv(**kwargs)


def test_observation_noise_is_drawn_from_the_env_generator():
    env = VRDLanderEnv(sensor_noise=0.1)
    o1, _ = env.reset(seed=3)
    o2, _ = env.reset(seed=3)
    np.testing.assert_array_equal(o1, o2)
    clean, _ = VRDLanderEnv().reset(seed=3)
    assert np.any(o1[:5] != clean[:5]) and np.all(o1[5:] == clean[5:])
