"""The passive baselines: names, configurations, and every one on every scenario group."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest

from vrd_gym import ENV_ID, SPRING_MODELS, LanderParams, simulate_drop
from vrd_gym.benchmark import SUITE, evaluate
from vrd_gym.policies import ConstantPolicy, PassiveBaseline, make_policy, policy_names

BASELINES = {name: make_policy(name) for name in policy_names("baselines")}


def test_the_table4_configurations_and_eq27_are_there():
    expected = {f"passive-{s}{suffix}" for s in ("vrd", "linear", "preloaded",
                                                 "preloaded-zero-stiffness")
                for suffix in ("", "-undamped")} | {"passive-vrd-eq27"}
    assert set(BASELINES) == expected
    for name, b in BASELINES.items():
        assert isinstance(b, PassiveBaseline) and b.name == name and b.kind == "passive"
        assert b.spring in SPRING_MODELS
        assert b.damped == (not name.endswith("-undamped"))
        assert b.env_overrides["spring"] == b.spring
        assert b.env_overrides["damped"] == b.damped


def test_the_passive_action_is_constant_with_the_ratchet_free():
    b = make_policy("passive-linear")
    np.testing.assert_array_equal(b.act(np.zeros(9, np.float32)), [-1.0, -1.0])
    assert b.act(np.zeros((5, 9), np.float32)).shape == (5, 2)
    env = gym.make(ENV_ID, **b.env_overrides)
    layout = env.unwrapped.observation_layout
    obs, _ = env.reset(seed=0)
    b.reset()
    for _ in range(50):
        obs, *_ = env.step(b.act(obs))
        seen = layout.decode(obs)
        assert seen["ratchet_engaged"] == 0.0
        # the commanded damping at c_min = 0: only the passive 0.01 acts
        assert seen["damping_command_Nms_per_rad"] == 0.0


def test_unknown_name_lists_the_valid_ones():
    with pytest.raises(ValueError, match="passive-vrd-eq27"):
        make_policy("passive-magic")
    with pytest.raises(ValueError, match="finite numbers"):
        ConstantPolicy((0.0, math.nan))
    with pytest.raises(ValueError, match="spring = 'coil'"):
        PassiveBaseline("coil")


@pytest.mark.parametrize("name", ["passive-vrd", "passive-linear-undamped"])
def test_a_passive_landing_is_the_physics_core_drop(name):
    """The environment with the passive action is the simulation of the paper's lander."""
    b = make_policy(name)
    ev = evaluate([b], [SUITE["nominal"]], episodes=1)
    m = ev.results[0].metrics
    ref = simulate_drop(LanderParams(spring_model=b.spring, damped=b.damped)).metrics
    assert m["peak_over_best_mean"] == pytest.approx(ref.peak_over_best, rel=1e-6)
    assert m["bottom_out_rate"] == float(ref.bottomed_out)


@pytest.mark.slow
def test_every_baseline_runs_on_every_scenario_group():
    ev = evaluate(list(BASELINES.values()), episodes=3)
    assert len(ev.results) == len(BASELINES) * len(SUITE)
    for r in ev.results:
        assert r.kind == "passive"
        assert math.isfinite(r.metrics["return_mean"]) and r.metrics["return_mean"] < 0
        assert r.metrics["peak_over_best_mean"] > 1.0  # nothing beats the best possible
    # Table 2's own drop bottoms out for every passive design (docs/model.md)
    for name in BASELINES:
        assert ev.result(name, "nominal").metrics["bottom_out_rate"] == 1.0
