"""The planar lander's policies and benchmark: the heuristics' laws in numbers, the oracle never
worse than a heuristic, the planar suite, its statements and the per-policy envelope."""

from __future__ import annotations

import math

import numpy as np
import pytest

from experiments import policy_envelope
from vrd_gym import PLANAR_ENV_ID
from vrd_gym.benchmark import evaluate
from vrd_gym.benchmark.report import headroom, headroom_statement, to_json
from vrd_gym.benchmark.suite import SUITES
from vrd_gym.envs.planar import PlanarEnvConfig, planar_observation_layout
from vrd_gym.params import LanderParams
from vrd_gym.policies import make_policy, policy_names, rollout
from vrd_gym.policies.oracle.planar import (
    PlanarOraclePolicy,
    PlanarOracleSettings,
    load,
    planar_base_schedules,
    planar_oracle_schedule,
)
from vrd_gym.policies.passive import PlanarPassiveBaseline
from vrd_gym.policies.planar import PlanarConstantForce, PlanarLevelling

LAYOUT = planar_observation_layout(0.2)
LEG = LanderParams()


def obs(**values: float) -> np.ndarray:
    v = {name: 0.0 for name in LAYOUT.names}
    v.update(values)
    return LAYOUT.encode(v).astype(np.float64)


def c_of(action: float, c_max: float = 0.2) -> float:
    return (action + 1.0) / 2.0 * c_max


def test_registered_for_the_planar_env() -> None:
    assert {"planar-constant-force", "planar-levelling", "planar-constant-force-locked"} <= set(
        policy_names("heuristics", env_id=PLANAR_ENV_ID))
    assert "planar-passive-vrd-undamped" in policy_names("baselines", env_id=PLANAR_ENV_ID)
    assert not set(policy_names(env_id=PLANAR_ENV_ID)) & set(policy_names())
    p = make_policy("planar-passive-linear")
    assert isinstance(p, PlanarPassiveBaseline) and p.env_overrides["action_mode"] == "damping"
    np.testing.assert_array_equal(p.act(np.zeros(16)), [-1, -1, -1, -1])


def test_the_locked_law_is_constant_force_with_both_ratchets_engaged() -> None:
    """Its damping is the constant-force law's, step by step; its ratchets always engaged."""
    locked, free = make_policy("planar-constant-force-locked"), make_policy("planar-constant-force")
    locked.reset(3)
    free.reset(3)
    rng = np.random.default_rng(0)
    for _ in range(20):
        o = np.stack([obs(leg1_deflection_fraction=rng.uniform(0, 0.5),
                          leg1_rate_rad_s=rng.uniform(-3, 8), leg1_contact=1.0,
                          legs23_deflection_fraction=rng.uniform(0, 0.5),
                          legs23_rate_rad_s=rng.uniform(-3, 8), legs23_contact=1.0)
                      for _ in range(3)])
        a, b = locked.act(o), free.act(o)
        np.testing.assert_array_equal(a[:, [0, 2]], b[:, [0, 2]])
        np.testing.assert_array_equal(a[:, [1, 3]], 1.0)


def test_constant_force_law_in_numbers() -> None:
    """A compressing leg gets (F - F_d) L / rate; a leg off the ground gets c_min."""
    pol = PlanarConstantForce(stroke_fraction=0.9)
    frac, rate = 0.2, 5.0
    o = obs(leg1_deflection_fraction=frac, leg1_rate_rad_s=rate, leg1_contact=1.0)
    a = pol.act(o)
    theta = LEG.rest_angle_rad + frac * LEG.stroke_angle_rad
    lever = LEG.leg_length_m * math.cos(theta)
    travelled = LEG.leg_length_m * (math.sin(theta) - math.sin(LEG.rest_angle_rad))
    v = rate * lever
    force = LEG.chassis_mass_per_leg_kg * (
        LEG.gravity_m_s2 + v * v / (2 * (0.9 * LEG.available_stroke_m - travelled)))
    c = (force - LEG.design_foot_force_N) * lever / rate - LEG.effective_hinge_damping
    # the action is float32-rounded on its way through the observation
    assert c_of(a[0]) == pytest.approx(min(max(c, 0.0), 0.2), rel=1e-4, abs=1e-6)
    assert a[2] == -1.0 and a[1] == -1.0 and a[3] == -1.0  # legs 2-3 in the air; no ratchet


def test_ratchet_latches_at_a_legs_inversion() -> None:
    pol = PlanarConstantForce()
    pol.act(obs(leg1_deflection_fraction=0.3, leg1_rate_rad_s=4.0, leg1_contact=1.0))
    a = pol.act(obs(leg1_deflection_fraction=0.35, leg1_rate_rad_s=-0.5, leg1_contact=1.0))
    assert a[1] == 1.0 and a[3] == -1.0 and a[0] == -1.0  # latched, damper open
    a = pol.act(obs(leg1_deflection_fraction=0.3, leg1_rate_rad_s=2.0, leg1_contact=1.0))
    assert a[1] == 1.0  # stays latched


def test_levelling_shifts_damping_against_the_pitch_rate_and_locks_on_the_turn() -> None:
    pol = PlanarLevelling(k_rate=0.05, stroke_fraction=0.9)
    base = PlanarConstantForce(stroke_fraction=0.9)
    legs = dict(leg1_deflection_fraction=0.1, leg1_rate_rad_s=3.0, leg1_contact=1.0,
                legs23_deflection_fraction=0.1, legs23_rate_rad_s=3.0, legs23_contact=1.0)
    a0 = base.act(obs(**legs))
    a = pol.act(obs(pitch_rate_rad_s=1.0, **legs))  # leg 1 rises: stiffen legs 2-3
    dc = 0.05 * 1.0
    assert c_of(a[0]) == pytest.approx(max(c_of(a0[0]) - dc, 0.0), abs=1e-5)
    assert c_of(a[2]) == pytest.approx(min(c_of(a0[2]) + dc, 0.2), abs=1e-5)
    assert a[1] == -1.0 and a[3] == -1.0
    a = pol.act(obs(pitch_rate_rad_s=-1.0, **legs))  # the rotation turns: both ratchets
    assert a[1] == 1.0 and a[3] == 1.0
    assert pol.act(obs(pitch_rate_rad_s=0.05, **legs))[0] == -1.0  # locked: dampers open


def test_heuristics_run_in_every_domain() -> None:
    for domain in ("flat", "slopes", "lunar", "small-body"):
        run = rollout(make_policy("planar-levelling"), PlanarEnvConfig(domain=domain),
                      n_episodes=2, seed=5, env=PLANAR_ENV_ID)
        assert np.all(np.isfinite(run.returns))


@pytest.mark.slow
def test_oracle_never_worse_than_any_heuristic(tmp_path) -> None:
    cfg = PlanarEnvConfig(domain="slopes")
    settings = PlanarOracleSettings(max_generations=2, popsize=4)
    venv_params = rollout(make_policy("planar-constant-force"), cfg, n_episodes=3, seed=200000,
                          env=PLANAR_ENV_ID).params
    for i, p in enumerate(venv_params):
        r = planar_oracle_schedule(p, cfg, seed=200000 + i, settings=settings, cache=tmp_path)
        for name in policy_names("heuristics", env_id=PLANAR_ENV_ID):
            h = rollout(make_policy(name), cfg, params=p, seed=200000 + i, env=PLANAR_ENV_ID)
            assert r.base_returns[name] == h.returns[0]  # the base is the heuristic's landing
            assert r.episode_return >= h.returns[0]
        replay = rollout(r.actions, cfg.replace(action_mode="damping+ratchet"), params=p,
                         env=PLANAR_ENV_ID)
        assert replay.returns[0] == r.episode_return
        again = load(tmp_path / f"{r.key}.json", r.key)
        assert again is not None and again.episode_return == r.episode_return
        (tmp_path / f"{r.key}.json").write_text('{"key": 1}')
        assert load(tmp_path / f"{r.key}.json", r.key) is None


def test_bases_hold_every_heuristic() -> None:
    p = PlanarEnvConfig(domain="slopes").domain.fixed_params
    names = {b.name for b in planar_base_schedules(p, PlanarEnvConfig(), seed=3)}
    assert set(policy_names("heuristics", env_id=PLANAR_ENV_ID)) <= names


@pytest.mark.slow
def test_planar_suite_runs_with_scores_and_headroom(tmp_path) -> None:
    suite = SUITES["planar"]
    assert list(suite.groups) == ["flat", "slopes", "lunar", "small-body"]
    oracle = PlanarOraclePolicy(PlanarOracleSettings(max_generations=1, popsize=4),
                                cache=tmp_path, progress=False, max_episodes=2)
    pols = [make_policy("planar-passive-vrd"), make_policy("planar-constant-force"),
            make_policy("planar-levelling"), oracle]
    ev = evaluate(pols, suite.resolve("slopes,lunar"), suite=suite, episodes=3)
    for g in ("slopes", "lunar"):
        passive = ev.result("planar-passive-vrd", g)
        assert passive is not None and passive.normalised_score == 0.0
        assert ev.result("planar-oracle", g).normalised_score == 1.0
        h = headroom(ev, g)
        assert h is not None and h["n_pairs"] == 2 and h["gap"] >= 0.0
        assert h["verdict"] in ("beats", "level with")
        assert ("beats" if h["verdict"] == "beats" else "is level with") in \
            headroom_statement(h)
    out = to_json(ev)
    assert len(out["headroom"]) == 2 and out["env_id"] == PLANAR_ENV_ID


@pytest.mark.slow
def test_policy_envelope_smoke(tmp_path) -> None:
    res = policy_envelope.main(["--grid", "2", "--out", str(tmp_path), "--policies",
                "planar-passive-vrd,planar-constant-force", "--json"])
    assert set(res["policies"]) == {"planar-passive-vrd", "planar-constant-force"}
    for row in res["policies"].values():
        for chart in ("horizontal_velocity", "pitch"):
            assert np.array(row[chart]["safe"]).shape == (2, 2)
            assert row[chart]["area"] >= 0.0
    assert (tmp_path / "policy_envelope.png").is_file()
    assert policy_envelope.main(["--grid", "2", "--out", str(tmp_path), "--policies",
                 "planar-passive-vrd,planar-constant-force", "--json"]) == res  # cached
