"""The oracle (vrd_gym.policies.oracle): a known answer, never worse than the heuristics, the
cache, determinism with the seed, and an exact replay through the environment."""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np
import pytest

from vrd_gym.benchmark import SUITE, oracle_suite
from vrd_gym.benchmark.stats import return_gap
from vrd_gym.envs import EnvConfig
from vrd_gym.params import LanderParams
from vrd_gym.policies import make_policy, policy_names, rollout
from vrd_gym.policies.oracle import (
    OraclePolicy,
    OracleSettings,
    Schedule,
    base_schedules,
    cache_dir,
    hat_weights,
    oracle_env,
    oracle_key,
    oracle_schedule,
)
from vrd_gym.policies.oracle import optimiser as O

#: A small budget: the properties below hold for any budget (the bases are candidates).
FAST = OracleSettings(popsize=6, starts=(("scale", 0.3),), n_start_bases=1, max_generations=6,
                      prune_after=2, patience=3)


# ============================================================== the known answer ==
def constant_force_by_hand(p: LanderParams, c_max: float, margin: float,
                           steps: int = 1500, dt: float = 1e-3) -> np.ndarray:
    """The constant total foot force that stops the chassis in ``(1 - margin) Y``: the damper
    adds ``F* - F_c`` to the drum's ``F_c``, ``c = (F* - F_c) (s cos theta)^2 / v`` along the
    planned motion (a nearly massless leg), the ratchet engaged at the planned inversion."""
    v0, g, s = p.touchdown_speed_m_s, p.gravity_m_s2, p.leg_length_m
    a = v0**2 / (2.0 * (1.0 - margin) * p.available_stroke_m)
    force = p.lander_mass_kg / 3.0 * (g + a)
    y_td = -s * math.sin(p.rest_angle_rad)
    out = np.tile([-1.0, 1.0], (steps, 1))
    for k in range(steps):
        t = k * dt
        if t >= v0 / a:
            break
        v = v0 - a * t
        theta = math.asin(-(y_td - (v0 * t - 0.5 * a * t * t)) / s)
        c = (force - p.design_foot_force_N) * (s * math.cos(theta)) ** 2 / v
        out[k] = (np.clip(2.0 * (c - p.effective_hinge_damping) / c_max - 1.0, -1.0, 1.0), -1.0)
    return out


def test_known_answer_massless_leg_constant_force() -> None:
    """With a nearly massless leg and a damper strong enough, a constant total foot force is
    optimal: from the heuristics alone (no plan of the oracle's own), the optimiser reaches the
    hand-computed schedule's return within 1 %, with a deceleration that is nearly constant."""
    p = LanderParams(leg_mass_kg=1e-3)
    env = EnvConfig(c_max=1.0)
    # the 1 % stroke margin keeps the hand schedule off the end stop (0 % bottoms out)
    hand = rollout(constant_force_by_hand(p, 1.0, 0.01), env, params=p)
    r_hand = float(hand.returns[0])
    assert not hand.infos[0]["bottomed_out"]
    assert -1.10 < r_hand < -1.0  # peak/best ~1.04, the ground's rebound ~0.04

    r = oracle_schedule(p, env, OracleSettings(plans=()), cache=False)
    assert r.best_heuristic[1] < r_hand - 0.1  # the heuristics start far from it
    assert r.episode_return >= r_hand - 0.01 * abs(r_hand)
    assert r.info["peak_over_best"] < 1.05
    assert not r.info["bottomed_out"] and not r.info["crashed"]
    # no better than a constant deceleration over the stroke and the ground's give allows
    assert r.episode_return < -0.95


# =========================================================== never worse than them ==
def _benchmark_cases() -> list[tuple[str, int, EnvConfig]]:
    """Benchmark episodes: (case, seed, config) from the suite."""
    cases = []
    for group, names, n in (("nominal", None, 1), ("table5", None, 3),
                            ("gravity", ("moon",), 1), ("drop-height", ("H=1m",), 1)):
        for sc in SUITE[group].scenarios:
            if names is None or sc.name in names:
                cases += [(sc.name, sc.seed + i, sc.config) for i in range(n)]
    return cases


@pytest.mark.parametrize("case,seed,config", _benchmark_cases(),
                         ids=[f"{c}-{s}" for c, s, _ in _benchmark_cases()])
def test_never_worse_than_the_best_heuristic(case: str, seed: int, config: EnvConfig) -> None:
    """On benchmark episodes the oracle's return, replayed through the environment, is at
    least the best heuristic's (of the same leg) in the benchmark's own runner, and the replay
    reproduces the optimised return exactly."""
    policy = OraclePolicy(FAST, cache=False, progress=False)
    info = rollout(policy, config, seed=seed).infos[0]
    result = policy.results[0]
    assert info["episode_return"] == result.episode_return
    best = -math.inf
    for name in policy_names("heuristics"):
        h = make_policy(name)
        if h.env_overrides.get("spring", "vrd") != "vrd":
            continue  # a controller of another leg
        best = max(best, rollout(h, config, seed=seed).infos[0]["episode_return"])
    assert info["episode_return"] >= best


# ========================================================================= cache ==
def test_cache_hit_does_not_optimise(tmp_path, monkeypatch) -> None:
    p = LanderParams(gravity_m_s2=3.721)
    first = oracle_schedule(p, None, FAST, cache=tmp_path)
    assert not first.from_cache
    assert (tmp_path / f"{first.key}.json").is_file()

    def no(*args: Any, **kwargs: Any) -> None:
        raise AssertionError("optimised again instead of using the cache")

    monkeypatch.setattr(O, "_optimise", no)
    again = oracle_schedule(p, None, FAST, cache=tmp_path)
    assert again.from_cache
    assert again.episode_return == first.episode_return
    np.testing.assert_array_equal(again.actions, first.actions)
    assert again.history == first.history
    # the policy reads the same file; through the environment variable as well
    monkeypatch.setenv("VRD_GYM_CACHE", str(tmp_path / "root"))
    assert cache_dir() == tmp_path / "root" / "oracle"
    policy = OraclePolicy(FAST, cache=tmp_path, progress=False)
    policy.reset(1)
    policy.plan([p], EnvConfig())
    assert policy.results[0].from_cache
    # another scenario, setting or environment is another key
    assert oracle_key(p, None, FAST) == first.key
    assert oracle_key(p.replace(lander_mass_kg=1.0), None, FAST) != first.key
    assert oracle_key(p, None, OracleSettings(seed=1)) != first.key
    assert oracle_key(p, EnvConfig(w_crash=5.0), FAST) != first.key
    assert oracle_key(p, EnvConfig(sensor_noise=0.1, domain="table5"), FAST) == first.key


def test_deterministic_with_the_seed() -> None:
    p = LanderParams()
    a = oracle_schedule(p, None, FAST, cache=False)
    b = oracle_schedule(p, None, FAST, cache=False)
    assert a.history == b.history and a.evaluations == b.evaluations
    np.testing.assert_array_equal(a.actions, b.actions)
    assert a.history[-1] > a.history[0]  # it improved on its bases
    assert all(y >= x for x, y in zip(a.history, a.history[1:], strict=False))
    c = oracle_schedule(p, None, dataclasses.replace(FAST, seed=7), cache=False)
    assert c.history != a.history


# ================================================================== the pieces ==
def test_schedule_at_zero_is_its_base() -> None:
    p = LanderParams(drop_height_m=0.75)
    env = oracle_env(None)
    base = base_schedules(p, None, (0.9,))[0]
    for mode in ("scale", "shift"):
        s = Schedule(base, p, env, OracleSettings(), mode)
        a = s.actions(np.zeros((1, s.dim)))[0, : len(base.actions)]
        np.testing.assert_allclose(a, base.actions, atol=1e-12)
    # the offsets interpolate linearly between the knots and hold past the ends
    knots = np.array([0.0, 0.5, 2.0])
    t = np.linspace(-1.0, 3.0, 101)
    w = hat_weights(t, knots)
    values = np.array([1.0, -2.0, 5.0])
    np.testing.assert_allclose(w @ values, np.interp(t, knots, values), atol=1e-12)


def test_policy_needs_the_episodes() -> None:
    policy = OraclePolicy(FAST, cache=False, progress=False)
    assert policy.name == "oracle" and policy.kind == "oracle"
    assert policy.env_overrides["action_mode"] == "damping+ratchet"
    assert policy.needs_episode_parameters
    policy.reset(2)
    with pytest.raises(RuntimeError, match="plan"):
        policy.act(np.zeros((2, 9), np.float32))
    with pytest.raises(ValueError, match="action_mode"):
        oracle_env(EnvConfig(action_mode="damping"))
    with pytest.raises(ValueError, match="max_episodes"):
        OraclePolicy(max_episodes=0)
    linear = make_policy("oracle-linear")
    assert linear.name == "oracle-linear" and linear.env_overrides["spring"] == "linear"


def test_return_gap() -> None:
    assert return_gap([-2.0, -3.0, -9.0], [-1.5, -2.0]) == pytest.approx(-0.75)
    assert math.isnan(return_gap([], [-1.0]))


def test_suite_with_progress_bar(tmp_path) -> None:
    rows = oracle_suite([SUITE["nominal"]], episodes=3, settings=FAST, cache=tmp_path)
    assert [(g, c, i) for g, c, i, _ in rows] == [("nominal", "nominal", 0)]
    assert rows[0][3].episode_return >= rows[0][3].best_heuristic[1]


def test_the_linear_legs_oracle_starts_from_that_legs_heuristics(tmp_path) -> None:
    p = LanderParams(spring_model="linear")
    r = oracle_schedule(p, None, FAST, cache=False)
    heuristics = set(policy_names("heuristics"))
    assert {n for n in r.base_returns if n in heuristics} == {
        "constant-force-linear", "ratchet-at-inversion-linear", "skyhook-ratchet-linear"}
    assert r.episode_return >= r.best_heuristic[1]
