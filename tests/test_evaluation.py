"""The benchmark: the suite, the runner, the metrics, the outputs and the command line."""

from __future__ import annotations

import json
import math
import subprocess
import sys

import numpy as np
import pytest

from vrd_gym.baselines import get_baseline
from vrd_gym.cli import main
from vrd_gym.evaluation import (
    METRICS,
    SUITE,
    compare,
    evaluate,
    resolve_policies,
    resolve_suite,
    run_episodes,
    summarise,
    to_json,
    write_report,
)
from vrd_gym.heuristics import get_heuristic


def test_the_suite_is_fixed():
    assert list(SUITE) == ["nominal", "table5", "gravity", "drop-height"]
    assert [s.randomised for s in SUITE["table5"].scenarios] == [True]
    assert not any(s.randomised for g in ("nominal", "gravity", "drop-height")
                   for s in SUITE[g].scenarios)
    assert len(SUITE["gravity"].scenarios) == 7
    heights = [s.env_kwargs["drop_height"] for s in SUITE["drop-height"].scenarios]
    assert min(heights) <= 0.2 and max(heights) >= 1.0
    # the sweep includes drops where the passive VRD bottoms out and drops where it does not
    ev = evaluate([get_baseline("passive-vrd")], [SUITE["drop-height"]], episodes=1)
    bottomed = [c["metrics"]["bottom_out_rate"] for c in ev.results[0].cases]
    assert 0.0 in bottomed and 1.0 in bottomed


def test_episodes_are_seeded_and_independent_of_the_batch_size():
    policy = get_heuristic("constant-force")
    a = run_episodes(policy, 5, seed=1000, env_kwargs={"domain": "table5"}, batch_size=2)
    b = run_episodes(policy, 5, seed=1000, env_kwargs={"domain": "table5"}, batch_size=5)
    c = run_episodes(policy, 2, seed=1003, env_kwargs={"domain": "table5"})
    ret = [i["episode_return"] for i in a.infos]
    assert ret == [i["episode_return"] for i in b.infos]
    assert ret[3:] == [i["episode_return"] for i in c.infos]
    assert len(set(ret)) == 5
    assert [p.lander_mass_kg for p in a.params] == [p.lander_mass_kg for p in b.params]


def test_the_return_is_the_sum_of_the_rewards_and_the_histories_are_recorded():
    batch = run_episodes(get_heuristic("skyhook"), 1, seed=0, record=True)
    h = batch.histories
    assert set(h) == {"t", "y", "vy", "phi", "theta", "acc", "damping", "ratchet"}
    n = int(np.isfinite(h["t"][:, 0]).sum())
    assert n > 10 and h["t"][0, 0] == 0.0
    assert np.nanmax(h["acc"]) == pytest.approx(batch.infos[0]["peak_deceleration"], rel=0.5)


def test_summarise_means_rates_and_the_censored_settling_time():
    infos = [
        {"episode_return": -2.0, "peak_over_best": 2.0, "eta_E_eff": 0.5, "rebound_height": 0.01,
         "bottomed_out": False, "crashed": False, "settled": True, "duration": 0.3,
         "peak_deceleration": 70.0},
        {"episode_return": -4.0, "peak_over_best": 3.0, "eta_E_eff": math.nan,
         "rebound_height": 0.03, "bottomed_out": True, "crashed": False, "settled": False,
         "duration": 1.5, "peak_deceleration": 110.0},
    ]
    m = summarise(infos)
    assert list(m) == list(METRICS)
    assert m["return_mean"] == -3.0 and m["return_std"] == 1.0
    assert m["eta_E_eff_mean"] == 0.5  # over the episodes that define it
    assert m["bottom_out_rate"] == 0.5 and m["settled_rate"] == 0.5
    assert m["settle_time_mean"] == pytest.approx((0.2 + 1.5) / 2)


def test_policy_and_suite_names():
    ps = resolve_policies("all", agents_dir=None)
    names = [p.name for p in ps]
    assert names[:9] == [n for n in names if n.startswith("passive-")]
    assert {"constant-force", "skyhook", "ratchet-at-inversion"} <= set(names)
    assert [p.name for p in resolve_policies("passive-vrd, skyhook", None)] == [
        "passive-vrd", "skyhook"]
    with pytest.raises(ValueError, match="unknown policy 'nope'.*constant-force"):
        resolve_policies("nope", None)
    mine = resolve_policies("vrd_gym.heuristics:RatchetAtInversion", None)
    assert mine[0].name == "ratchet-at-inversion"
    with pytest.raises(ValueError, match="cannot import"):
        resolve_policies("vrd_gym.heuristics:Nope", None)
    assert [g.name for g in resolve_suite("all")] == list(SUITE)
    with pytest.raises(ValueError, match="unknown scenario group"):
        resolve_suite("jupiter")


def test_results_and_json_carry_every_metric(tmp_path):
    policies = resolve_policies("passive-vrd,ratchet-at-inversion", None)
    ev = evaluate(policies, episodes=4, record_nominal=True)
    assert len(ev.results) == 2 * len(SUITE)
    r = ev.result("passive-vrd", "table5")
    assert r.n_episodes == 4 and r.kind == "passive"
    assert ev.result("ratchet-at-inversion", "gravity").n_episodes == 7
    data = json.loads(json.dumps(to_json(ev), allow_nan=False))
    for res in data["results"]:
        assert set(res) >= {"policy", "kind", "scenario", "n_episodes", "metrics"}
        assert set(res["metrics"]) == set(METRICS)
    assert compare(ev) is None  # no agent
    report = write_report(ev, tmp_path / "out")
    text = report.read_text()
    assert "passive-vrd" in text and "Table 5" in text
    for name in ("results.csv", "cases.csv", "results.json", "nominal_time_histories.png",
                 "bars_table5.png", "drop_height_sweep.png"):
        assert (tmp_path / "out" / name).stat().st_size > 0


def test_evaluate_command_json_parses(capsys):
    rc = main(["evaluate", "--policies", "passive-linear,constant-force", "--suite",
               "nominal,table5", "--episodes", "3", "--json"])
    assert rc == 0
    data = json.loads(capsys.readouterr().out)
    assert [(r["policy"], r["scenario"]) for r in data["results"]] == [
        ("passive-linear", "nominal"), ("passive-linear", "table5"),
        ("constant-force", "nominal"), ("constant-force", "table5")]
    for r in data["results"]:
        for key in ("return_mean", "peak_over_best_mean", "eta_E_eff_mean",
                    "rebound_height_mean", "bottom_out_rate", "settle_time_mean"):
            assert isinstance(r["metrics"][key], float)
        assert r["kind"] in ("passive", "heuristic")


def test_evaluate_command_tables_and_errors(capsys):
    assert main(["evaluate", "--policies", "skyhook", "--suite", "nominal"]) == 0
    out = capsys.readouterr().out
    assert "Nominal drop" in out and "skyhook" in out and "peak / best" in out
    assert main(["evaluate", "--policies", "nope"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("vrd-gym evaluate: error: --policies: unknown policy 'nope'")
    assert len(err.strip().splitlines()) == 1
    assert main(["evaluate", "--suite", "jupiter"]) == 2
    assert main(["evaluate", "--episodes", "0"]) == 2


def test_the_evaluation_does_not_import_stable_baselines3_for_baselines():
    code = (
        "import sys\n"
        "from vrd_gym.evaluation import evaluate, resolve_policies, SUITE\n"
        "evaluate(resolve_policies('all', None), [SUITE['nominal']])\n"
        "assert 'stable_baselines3' not in sys.modules and 'torch' not in sys.modules\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True, timeout=120)


def test_the_oracle_gap_is_reported(tmp_path, monkeypatch):
    from vrd_gym.oracle import OraclePolicy, OracleSettings

    monkeypatch.setenv("VRD_GYM_CACHE", str(tmp_path / "cache"))
    cheap = OracleSettings(popsize=4, starts=(("scale", 0.3),), n_start_bases=1,
                           max_generations=3, patience=2, plans=(1.0,))
    oracle = OraclePolicy(cheap, max_episodes=2, progress=False)
    assert "oracle" not in [p.name for p in resolve_policies("all", None)]
    assert [p.name for p in resolve_policies("oracle", None)] == ["oracle"]
    ev = evaluate([get_heuristic("constant-force"), oracle],
                  [SUITE["nominal"], SUITE["table5"]], episodes=3)
    assert ev.result("oracle", "table5").n_episodes == 2  # capped: its first two episodes
    r, o = ev.result("constant-force", "table5"), ev.result("oracle", "table5")
    assert r.n_episodes == 3 and len(r.cases[0]["returns"]) == 3
    gap = np.mean(np.subtract(r.cases[0]["returns"][:2], o.cases[0]["returns"]))
    assert r.metrics["return_gap_to_oracle"] == pytest.approx(gap)
    for res in ev.results:
        assert math.isfinite(res.metrics["return_gap_to_oracle"])
        assert math.isfinite(res.cases[0]["metrics"]["return_gap_to_oracle"])
    assert o.metrics["return_gap_to_oracle"] == 0.0
    data = json.loads(json.dumps(to_json(ev), allow_nan=False))
    gaps = {(d["policy"], d["scenario"]): d["metrics"]["return_gap_to_oracle"]
            for d in data["results"]}
    assert gaps[("constant-force", "nominal")] == pytest.approx(
        ev.result("constant-force", "nominal").metrics["return_gap_to_oracle"])
    assert all(isinstance(g, float) for g in gaps.values())
    text = write_report(ev, tmp_path / "out").read_text()
    assert "Δ oracle" in text and "(oracle: the first 2; Δ oracle over those)" in text
    assert compare(ev) is None  # the oracle is not an agent
    # without the oracle the gap is NaN (null in the JSON)
    ev2 = evaluate([get_heuristic("constant-force")], [SUITE["nominal"]])
    assert math.isnan(ev2.results[0].metrics["return_gap_to_oracle"])
    assert to_json(ev2)["results"][0]["metrics"]["return_gap_to_oracle"] is None


def test_evaluate_command_oracle_episodes_option(capsys):
    assert main(["evaluate", "--policies", "oracle", "--oracle-episodes", "0"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("vrd-gym evaluate: error: --oracle-episodes: must be at least 1")
    assert len(err.strip().splitlines()) == 1
