"""The oracle (vrd_gym.oracle): a known answer, never worse than the heuristics, the cache,
determinism with the seed, and an exact replay through the environment."""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np
import pytest

from vrd_gym import oracle as O
from vrd_gym.evaluation import SUITE, run_episodes
from vrd_gym.heuristics import get_heuristic, heuristic_names
from vrd_gym.oracle import (
    OraclePolicy,
    OracleSettings,
    Schedule,
    base_schedules,
    oracle_schedule,
    return_gap,
    simulate_schedules,
)
from vrd_gym.params import LanderParams

#: A small budget: the properties below hold for any budget (the bases are candidates).
FAST = OracleSettings(popsize=6, starts=(("scale", 0.3),), n_start_bases=1, max_generations=6,
                      prune_after=2, patience=3)


def replay(policy: OraclePolicy, n: int, seed: int, env_kwargs: dict[str, Any]) -> list[dict]:
    """The evaluation's episode loop (``run_episodes``) with the oracle's hook: ``n`` episodes
    seeded ``seed, seed + 1, ...``; their last-step infos."""
    from vrd_gym.envs.vector import VRDLanderVectorEnv

    kwargs = {**env_kwargs, **policy.env_kwargs}
    env = VRDLanderVectorEnv(n, **kwargs)
    obs, _ = env.reset(seed=seed)
    policy.reset(n)
    policy.set_episodes(list(env.params), kwargs)
    done = np.zeros(n, dtype=np.bool_)
    infos: list[dict] = [{}] * n
    while not done.all():
        action = np.asarray(policy.act(obs), dtype=np.float64).reshape(n, 2)
        action[done] = 0.0
        obs, _, term, trunc, info = env.step(np.ascontiguousarray(action))
        for i in np.flatnonzero((term | trunc) & ~done):
            infos[i] = {k: v[i] for k, v in info.items() if k[0] != "_"}
        done |= term | trunc
    return infos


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
    env = {"c_max": 1.0}
    # the 1 % stroke margin keeps the hand schedule off the end stop (0 % bottoms out)
    hand = simulate_schedules(p, constant_force_by_hand(p, 1.0, 0.01)[None], env)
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
def _benchmark_cases() -> list[tuple[str, int, dict[str, Any]]]:
    """Benchmark episodes: (case, seed, env_kwargs) from the suite."""
    cases = []
    for group, names, n in (("nominal", None, 1), ("table5", None, 3),
                            ("gravity", ("moon",), 1), ("drop-height", ("H=1m",), 1)):
        for sc in SUITE[group].scenarios:
            if names is None or sc.name in names:
                cases += [(sc.name, sc.seed + i, dict(sc.env_kwargs)) for i in range(n)]
    return cases


@pytest.mark.parametrize("case,seed,env_kwargs", _benchmark_cases(),
                         ids=[f"{c}-{s}" for c, s, _ in _benchmark_cases()])
def test_never_worse_than_the_best_heuristic(case: str, seed: int,
                                             env_kwargs: dict[str, Any]) -> None:
    """On benchmark episodes the oracle's return, replayed through the environment, is at
    least the best heuristic's (of the same leg) in the benchmark's own runner, and the replay
    reproduces the optimised return exactly."""
    policy = OraclePolicy(FAST, cache=False, progress=False)
    info = replay(policy, 1, seed, env_kwargs)[0]
    result = policy.results[0]
    assert info["episode_return"] == result.episode_return
    best = -math.inf
    for name in heuristic_names():
        h = get_heuristic(name)
        if h.env_kwargs.get("spring", "vrd") != "vrd":
            continue  # a controller of another leg
        batch = run_episodes(h, 1, seed=seed, env_kwargs=env_kwargs)
        best = max(best, batch.infos[0]["episode_return"])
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
    assert O.cache_dir() == tmp_path / "root" / "oracle"
    policy = OraclePolicy(FAST, cache=tmp_path, progress=False)
    policy.reset(1)
    policy.set_episodes([p], {})
    assert policy.results[0].from_cache
    # another scenario, setting or environment is another key
    assert O.oracle_key(p, None, FAST) == first.key
    assert O.oracle_key(p.replace(lander_mass_kg=1.0), None, FAST) != first.key
    assert O.oracle_key(p, None, OracleSettings(seed=1)) != first.key
    assert O.oracle_key(p, {"w_crash": 5.0}, FAST) != first.key
    assert O.oracle_key(p, {"sensor_noise": 0.1, "domain": "table5"}, FAST) == first.key


def test_deterministic_with_the_seed() -> None:
    p = LanderParams()
    a = oracle_schedule(p, None, FAST, cache=False)
    b = oracle_schedule(p, None, FAST, cache=False)
    assert a.history == b.history and a.evaluations == b.evaluations
    np.testing.assert_array_equal(a.actions, b.actions)
    assert a.history[-1] > a.history[0]  # it improved on its bases
    assert all(y >= x for x, y in zip(a.history, a.history[1:]))
    c = oracle_schedule(p, None, dataclasses.replace(FAST, seed=7), cache=False)
    assert c.history != a.history


# ================================================================== the pieces ==
def test_schedule_at_zero_is_its_base() -> None:
    p = LanderParams(drop_height_m=0.75)
    env = O._env_config(None)
    base = base_schedules(p, env, (0.9,))[0]
    for mode in ("scale", "shift"):
        s = Schedule(base, p, env, OracleSettings(), mode)
        a = s.actions(np.zeros((1, s.dim)))[0, : len(base.actions)]
        np.testing.assert_allclose(a, base.actions, atol=1e-12)
    w = O._hat_weights(np.linspace(-1.0, 3.0, 101), np.array([0.0, 0.5, 2.0]))
    np.testing.assert_allclose(w.sum(axis=1), 1.0)


def test_policy_needs_the_episodes() -> None:
    policy = OraclePolicy(FAST, cache=False, progress=False)
    assert policy.name == "oracle" and policy.kind == "oracle"
    assert policy.env_kwargs["action_mode"] == "damping+ratchet"
    policy.reset(2)
    with pytest.raises(RuntimeError, match="set_episodes"):
        policy.act(np.zeros((2, 9), np.float32))
    with pytest.raises(ValueError, match="action_mode"):
        O._env_config({"action_mode": "damping"})
    with pytest.raises(ValueError, match="max_episodes"):
        OraclePolicy(max_episodes=0)


def test_return_gap() -> None:
    assert return_gap([-2.0, -3.0, -9.0], [-1.5, -2.0]) == pytest.approx(-0.75)
    assert math.isnan(return_gap([], [-1.0]))


def test_suite_with_progress_bar(tmp_path) -> None:
    rows = O.oracle_suite([SUITE["nominal"]], episodes=3, settings=FAST, cache=tmp_path)
    assert [(g, c, i) for g, c, i, _ in rows] == [("nominal", "nominal", 0)]
    assert rows[0][3].episode_return >= rows[0][3].best_heuristic[1]
