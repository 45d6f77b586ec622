"""The benchmark (vrd_gym.benchmark): the suite, the runner, the metrics, the outputs and the
command line."""

from __future__ import annotations

import csv
import json
import math
import subprocess
import sys

import numpy as np
import pytest

from vrd_gym.benchmark import (
    METRICS,
    SUITE,
    SUITES,
    compare,
    episode_records,
    evaluate,
    headline_markdown,
    resolve_suite,
    summarise,
    to_json,
    write_report,
)
from vrd_gym.benchmark.report import comparison_statement
from vrd_gym.cli import main
from vrd_gym.envs import EnvConfig
from vrd_gym.policies import ConstantPolicy, make_policy, resolve_policies, rollout
from vrd_gym.policies.oracle import OraclePolicy, OracleSettings


def test_the_suite_is_fixed():
    assert list(SUITE) == ["nominal", "table5", "gravity", "drop-height"]
    assert [s.randomised for s in SUITE["table5"].scenarios] == [True]
    assert not any(s.randomised for g in ("nominal", "gravity", "drop-height")
                   for s in SUITE[g].scenarios)
    assert len(SUITE["gravity"].scenarios) == 7
    heights = [s.env_kwargs["drop_height"] for s in SUITE["drop-height"].scenarios]
    assert min(heights) <= 0.2 and max(heights) >= 1.0
    assert all(isinstance(s.config, EnvConfig) for g in SUITE.values() for s in g.scenarios)
    assert SUITES["vrd"].groups is SUITE and SUITES["vrd"].env_id == "vrd_gym/VRDLander-v0"
    # the sweep includes drops where the passive VRD bottoms out and drops where it does not
    ev = evaluate([make_policy("passive-vrd")], [SUITE["drop-height"]], episodes=1)
    bottomed = [c.metrics["bottom_out_rate"] for c in ev.results[0].cases]
    assert 0.0 in bottomed and 1.0 in bottomed


def test_summarise_means_rates_and_the_censored_settling_time():
    infos = [
        {"episode_return": -2.0, "peak_over_best": 2.0, "eta_E_eff": 0.5, "rebound_height": 0.01,
         "bottomed_out": False, "crashed": False, "settled": True, "duration": 0.3,
         "peak_deceleration": 70.0, "friction_locked": False},
        {"episode_return": -4.0, "peak_over_best": 3.0, "eta_E_eff": math.inf,  # undefined
         "rebound_height": 0.03, "bottomed_out": True, "crashed": False, "settled": False,
         "duration": 1.5, "peak_deceleration": 110.0, "friction_locked": True},
    ]
    m = summarise(episode_records(infos, EnvConfig()))
    assert list(m) == list(METRICS)
    assert m["return_mean"] == -3.0 and m["return_std"] == 1.0
    assert m["eta_E_eff_mean"] == 0.5  # over the episodes that define it
    assert m["bottom_out_rate"] == 0.5 and m["settled_rate"] == 0.5
    assert m["friction_locked_rate"] == 0.5
    # settled 0.1 s before the end; the unsettled episode counts as the 1.5 s limit
    assert m["settle_time_mean"] == pytest.approx((0.2 + 1.5) / 2)
    # the settle time and the time limit are the scenario's own
    other = summarise(episode_records(infos, EnvConfig(settle_time=0.05, max_episode_steps=800)))
    assert other["settle_time_mean"] == pytest.approx((0.25 + 0.8) / 2)


def test_policy_and_suite_names():
    ps = resolve_policies("all", agents_dir=None)
    names = [p.name for p in ps]
    assert names[:9] == [n for n in names if n.startswith("passive-")]
    assert {"constant-force", "skyhook", "ratchet-at-inversion"} <= set(names)
    assert [p.name for p in resolve_policies("passive-vrd, skyhook", None)] == [
        "passive-vrd", "skyhook"]
    with pytest.raises(ValueError, match="unknown policy 'nope'.*constant-force"):
        resolve_policies("nope", None)
    mine = resolve_policies("vrd_gym.policies.heuristics:RatchetAtInversion", None)
    assert mine[0].name == "ratchet-at-inversion"
    with pytest.raises(ValueError, match="cannot import"):
        resolve_policies("vrd_gym.policies.heuristics:Nope", None)
    assert [g.name for g in resolve_suite("all")] == list(SUITE)
    with pytest.raises(ValueError, match="unknown scenario group"):
        resolve_suite("jupiter")


@pytest.mark.slow
def test_results_and_json_carry_every_metric(tmp_path):
    policies = resolve_policies("passive-vrd,ratchet-at-inversion", None)
    ev = evaluate(policies, episodes=4, record_nominal=True)
    assert len(ev.results) == 2 * len(SUITE)
    r = ev.result("passive-vrd", "table5")
    assert r.n_episodes == 4 and r.kind == "passive"
    assert ev.result("ratchet-at-inversion", "gravity").n_episodes == 7
    data = json.loads(json.dumps(to_json(ev), allow_nan=False))
    for res in data["results"]:
        assert set(res) >= {"policy", "kind", "scenario", "n_episodes", "metrics",
                            "normalised_score", "normalised_score_ci_low", "leg"}
        assert set(res["metrics"]) == set(METRICS)
        assert res["normalised_score"] is None  # no oracle ran: no score
    assert compare(ev) is None  # no agent
    report = write_report(ev, tmp_path / "out")
    text = report.read_text()
    assert "passive-vrd" in text and "Table 5" in text
    for name in ("results.csv", "cases.csv", "episodes.csv", "results.json",
                 "nominal_time_histories.png", "bars_table5.png", "drop_height_sweep.png"):
        assert (tmp_path / "out" / name).stat().st_size > 0
    # the tidy per-episode table holds what the group table summarises
    with open(tmp_path / "out" / "episodes.csv") as fh:
        rows = [row for row in csv.DictReader(fh)
                if row["policy"] == "passive-vrd" and row["scenario"] == "table5"]
    assert len(rows) == 4
    assert np.mean([float(row["return"]) for row in rows]) == pytest.approx(
        r.metrics["return_mean"], rel=1e-12)
    # the report's defaults come from the scenarios' configurations
    assert "counts as the 1.5 s limit" in text and "+ 10 crashed" in text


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
        "from vrd_gym.benchmark import evaluate, SUITE\n"
        "from vrd_gym.policies import resolve_policies\n"
        "evaluate(resolve_policies('all', None), [SUITE['nominal']])\n"
        "assert 'stable_baselines3' not in sys.modules and 'torch' not in sys.modules\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True, timeout=120)


#: An oracle budget small enough for a test (its properties hold for any budget).
CHEAP = dict(popsize=4, starts=(("scale", 0.3),), n_start_bases=1, max_generations=3,
             patience=2, plans=(1.0,))


def test_the_oracle_gap_and_the_normalised_score(tmp_path, monkeypatch):
    monkeypatch.setenv("VRD_GYM_CACHE", str(tmp_path / "cache"))
    oracle = OraclePolicy(OracleSettings(**CHEAP), max_episodes=2, progress=False)
    assert "oracle" not in [p.name for p in resolve_policies("all", None)]
    assert [p.name for p in resolve_policies("oracle", None)] == ["oracle"]
    assert [p.name for p in resolve_policies("oracles", None)] == ["oracle", "oracle-linear"]
    ev = evaluate([make_policy("passive-vrd"), make_policy("constant-force"), oracle],
                  [SUITE["nominal"], SUITE["table5"]], episodes=3)
    assert ev.result("oracle", "table5").n_episodes == 2  # capped: its first two episodes
    r, o = ev.result("constant-force", "table5"), ev.result("oracle", "table5")
    assert r.n_episodes == 3 and len(r.cases[0].returns) == 3
    # the oracle starts from every heuristic of the leg: never worse on any landing, so the
    # gap of a heuristic is <= 0 on every case, and the oracle's own is 0
    for res in (r, ev.result("constant-force", "nominal")):
        assert res.metrics["return_gap_to_oracle"] <= 0.0
    assert o.metrics["return_gap_to_oracle"] == 0.0
    # the numbers are the landings' own: the heuristic's and the oracle's returns of a separate
    # rollout of the same seeds, and the oracle's optimised returns
    alone = rollout(make_policy("constant-force"), SUITE["table5"].scenarios[0].config,
                    n_episodes=2, seed=1000)
    optimised = [res.episode_return for res in oracle.results]
    np.testing.assert_array_equal(o.cases[0].returns, optimised)
    assert r.metrics["return_gap_to_oracle"] == pytest.approx(
        np.mean(alone.returns - np.array(optimised)), abs=1e-12)
    # the normalised score: 0 for the leg's passive design, 1 for its oracle, in between for a
    # heuristic that lands better than the passive design and no better than the oracle
    passive = ev.result("passive-vrd", "table5")
    assert passive.leg == "vrd" and passive.normalised_score == 0.0 and o.normalised_score == 1.0
    p_ret = np.array(passive.cases[0].returns[:2])
    expected = (alone.returns.mean() - p_ret.mean()) / (np.mean(optimised) - p_ret.mean())
    assert r.normalised_score == pytest.approx(expected, rel=1e-12)
    assert 0.0 < r.normalised_score <= 1.0 and r.normalised_episodes == 2
    lo, hi = r.normalised_score_ci
    assert lo <= r.normalised_score <= hi
    data = json.loads(json.dumps(to_json(ev), allow_nan=False))
    by = {(d["policy"], d["scenario"]): d for d in data["results"]}
    assert by[("constant-force", "table5")]["normalised_score"] == r.normalised_score
    assert by[("oracle", "nominal")]["normalised_score"] == 1.0
    text = write_report(ev, tmp_path / "out").read_text()
    assert "Δ oracle" in text and "(oracle: the first 2; Δ oracle and the score over those)" \
        in text
    assert compare(ev) is None  # the oracle is not an agent
    # without the oracle the gap and the score are NaN (null in the JSON), with a note
    ev2 = evaluate([make_policy("constant-force")], [SUITE["nominal"]])
    assert math.isnan(ev2.results[0].metrics["return_gap_to_oracle"])
    assert to_json(ev2)["results"][0]["metrics"]["return_gap_to_oracle"] is None
    assert to_json(ev2)["results"][0]["normalised_score"] is None
    assert "passive-vrd and oracle" in ev2.results[0].normalised_note


def test_evaluate_command_oracle_episodes_option(capsys):
    assert main(["evaluate", "--policies", "oracle", "--oracle-episodes", "0"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("vrd-gym evaluate: error: --oracle-episodes: must be at least 1")
    assert len(err.strip().splitlines()) == 1


def test_comparisons_carry_paired_intervals_and_the_statements_follow_them():
    """An agent (here a fixed action standing in for one) against the baselines and heuristics:
    each comparison is over the same landings, with its paired bootstrap interval, and the
    generated statement says "beats" exactly where the interval lies above zero."""
    agent = ConstantPolicy([0.0, 1.0], name="half-damping-ratchet", kind="agent")
    others = [make_policy(n) for n in ("passive-vrd", "ratchet-at-inversion", "constant-force")]
    ev = evaluate([*others, agent], [SUITE["table5"]], episodes=30)
    cmp = compare(ev)
    assert cmp is not None and cmp["agent"] == "half-damping-ratchet" and cmp["best"]
    alone = rollout(agent, SUITE["table5"].scenarios[0].config, n_episodes=30, seed=1000)
    for row in cmp["rows"]:
        theirs = rollout(make_policy(row["policy"]), SUITE["table5"].scenarios[0].config,
                         n_episodes=30, seed=1000)
        assert row["n_pairs"] == 30
        assert row["difference"] == pytest.approx(np.mean(alone.returns - theirs.returns),
                                                  abs=1e-12)
        assert row["ci_low"] <= row["difference"] <= row["ci_high"]
        expected = ("beats" if row["ci_low"] > 0 else "loses to" if row["ci_high"] < 0
                    else "level with")
        assert row["verdict"] == expected
    text = comparison_statement(cmp)
    for row in cmp["rows"]:
        if row["verdict"] != "beats":
            assert f"`{row['policy']}`" in text  # named with its interval
    assert ("beats" in text) == (cmp["counts"]["beats"] > 0)
    assert cmp["beats_all"] == (cmp["counts"]["beats"] == len(cmp["rows"]))
    data = json.loads(json.dumps(to_json(ev), allow_nan=False))
    assert {"difference", "ci_low", "ci_high", "verdict"} <= set(data["comparison"]["rows"][0])
    assert data["statements"] == headline_markdown(ev)


def test_the_oracle_command(tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("VRD_GYM_CACHE", str(tmp_path / "cache"))
    out = tmp_path / "oracle.json"
    assert main(["oracle", "--suite", "nominal", "--json", str(out)]) == 0
    rows = json.loads(out.read_text())
    assert [(r["group"], r["case"]) for r in rows] == [("nominal", "nominal")]
    assert rows[0]["return"] >= rows[0]["heuristic_return"]
    assert "1 landings (1 optimised now" in capsys.readouterr().out
    assert main(["oracle", "--spring", "coil"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("vrd-gym oracle: error: --spring:") and len(err.splitlines()) == 1
