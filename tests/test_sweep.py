"""Sweeps of training runs (agents.sweep, ``vrd-gym sweep``): the file's checks, the trials it
expands to, and the example sweep with a tiny budget on a local Ray (trained, checkpointed,
failed trials reported, resumed)."""

from __future__ import annotations

import csv
import json
import math
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

ROOT = Path(__file__).resolve().parents[1]
SHIPPED = ROOT / "agents" / "sweeps" / "shipped.yml"
sys.path.insert(0, str(ROOT))

pytest.importorskip("stable_baselines3")

from agents.sweep import SweepError, expand, load_sweep, parse_sweep  # noqa: E402
from vrd_gym.cli import main  # noqa: E402

#: A tiny budget for the example sweep (every option the test overrides).
TINY = ["--timesteps", "1024", "--eval-episodes", "2", "--evaluations", "2",
        "--group-episodes", "2"]


def test_the_example_sweep_is_the_manifest_s_runs():
    spec = load_sweep(SHIPPED)
    trials = expand(spec)
    assert [(t["algo"], t["env"], t["seed"], t["timesteps"]) for t in trials] == [
        ("ppo", "vrd", 0, 2_000_000), ("ppo", "vrd", 1, 2_000_000), ("ppo", "vrd", 2, 2_000_000),
        ("sac", "vrd", 0, 600_000), ("ppo", "linear", 0, 4_000_000)]
    # each trial carries the rl-zoo3 entry of its algorithm's file, as agents.train reads it
    shipped = yaml.safe_load((ROOT / "agents" / "hyperparams" / "ppo.yml").read_text())
    assert trials[0]["hyperparams"] == next(iter(shipped.values()))
    assert trials[4]["env_kwargs"] == {"spring": "linear"}
    assert spec.metric == "eval/return_mean" and spec.groups == ["table5", "nominal"]
    assert [t["timesteps"] for t in expand(spec, timesteps=99)] == [99] * 5
    # the three PPO seeds on the default task are one variant (their IQM), the others theirs
    assert len({t["variant"] for t in trials}) == 3


def test_grids_searches_and_draws_expand_seeded():
    data = {"name": "s", "envs": {"a": {}, "b": {"domain": "nominal"}},
            "num_samples": 3, "search_seed": 7,
            "grids": [{"algo": "ppo", "seed": [0, 1], "env": ["a", "b"], "timesteps": 64,
                       "overrides": {"gamma": {"grid_search": [0.9, 0.99]},
                                     "learning_rate": {"loguniform": [1e-5, 1e-3]},
                                     "n_epochs": 3}}]}
    trials = expand(parse_sweep(data))
    assert len(trials) == 2 * 2 * 3 * 2  # envs x gamma x draws x seeds
    assert len({t["id"] for t in trials}) == len(trials)
    assert {t["hyperparams"]["gamma"] for t in trials} == {0.9, 0.99}
    lrs = [t["hyperparams"]["learning_rate"] for t in trials]
    assert all(1e-5 <= lr <= 1e-3 for lr in lrs) and len(set(lrs)) == 2 * 2 * 3
    assert all(t["hyperparams"]["n_epochs"] == 3 for t in trials)
    # the seeds of one draw share it, and the variant
    assert trials[0]["hyperparams"] == trials[1]["hyperparams"]
    assert trials[0]["variant"] == trials[1]["variant"] != trials[2]["variant"]
    assert expand(parse_sweep(data)) == trials  # seeded


@pytest.mark.parametrize("change,message", [
    ({"colour": "red"}, "unknown key(s) colour"),
    ({"grids": []}, "grids: a list of grids"),
    ({"grids": [{"seed": 0}]}, "grids[0]: names no algo"),
    ({"grids": [{"algo": "dqnn"}]}, "grids[0].algo: algo = 'dqnn' is not a stable-baselines3"),
    ({"grids": [{"algo": "ppo", "env": "mars"}]}, "grids[0].env: 'mars' is not one of envs"),
    ({"grids": [{"algo": "ppo", "timesteps": 0}]}, "grids[0].timesteps: must be a whole number"),
    ({"grids": [{"algo": "td3"}]}, "grids[0].hyperparams: no hyperparameter file for 'td3'"),
    ({"grids": [{"algo": "ppo", "overrides": {"gamma": {"uniform": [1, 0]}}}]},
     "overrides.gamma.uniform: [low, high] with low < high"),
    ({"envs": {"x": {"spring": "rubber"}}}, "envs.x: spring"),
    ({"evaluation": {"groups": ["venus"]}}, "evaluation.groups: 'venus' is not one of"),
    ({"metric": "eval/height"}, "metric: 'height' is not one of"),
    ({"metric": "benchmark/gravity/return_mean"}, "benchmark/<group>/<metric> with a group"),
    ({"mode": "best"}, "mode: max or min"),
])
def test_a_bad_sweep_file_is_one_line_naming_the_key(change, message):
    data = {"name": "bad", "grids": [{"algo": "ppo"}], **change}
    with pytest.raises(SweepError) as err:
        parse_sweep(data, source="bad.yml")
    assert message in str(err.value) and "\n" not in str(err.value)


def test_the_command_line_lists_and_checks(capsys, tmp_path):
    assert main(["sweep", str(SHIPPED), "--list", "--timesteps", "512"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0] == "000-ppo-vrd-seed0: ppo on vrd {}, seed 0, 512 decisions"
    assert len(lines) == 5
    assert main(["sweep", str(tmp_path / "none.yml")]) == 2
    assert "no such sweep file" in capsys.readouterr().err
    assert main(["sweep", str(SHIPPED), "--timesteps", "0"]) == 2
    assert "--timesteps: must be at least 1; got 0" in capsys.readouterr().err
    assert main(["sweep", str(SHIPPED), "--resume", "--out", str(tmp_path / "x")]) == 2
    assert "--resume: no sweep 'shipped' to go on with" in capsys.readouterr().err


@pytest.mark.training
@pytest.mark.optional
@pytest.mark.slow
def test_the_example_sweep_with_a_tiny_budget(ray_session, tmp_path, capsys):
    out = tmp_path / "sweep"
    assert main(["sweep", str(SHIPPED), *TINY, "--out", str(out), "--json"]) == 0
    result = json.loads(capsys.readouterr().out)
    assert json.loads((out / "sweep.json").read_text()) == result
    trials = result["trials"]
    assert [t["status"] for t in trials] == ["done"] * 5
    for t in trials:
        assert t["timesteps_done"] >= 1024 and math.isfinite(t["metric"])
        assert t["metric"] == t["eval"]["return_mean"]
        assert [p["timesteps"] for p in t["learning_curve"]][0] == 0
        assert t["learning_curve"][-1]["eval/return_mean"] == t["metric"]
        for g in ("table5", "nominal"):
            assert math.isfinite(t["benchmark"][g]["return_mean"])
        assert (Path(t["model"]) / "model.zip").is_file()
    # the best trial of each algorithm on each environment, the IQM over PPO's three seeds
    assert set(result["best"]) == {"ppo/vrd", "sac/vrd", "ppo/linear"}
    ppo = [t for t in trials if t["algo"] == "ppo" and t["env"] == "vrd"]
    assert result["best"]["ppo/vrd"]["metric"] == max(t["metric"] for t in ppo)
    iqm = next(v for v in result["iqm"] if v["algo"] == "ppo" and v["env"] == "vrd")
    assert iqm["seeds"] == [0, 1, 2]
    assert iqm["iqm"] == pytest.approx(np.mean([t["metric"] for t in ppo]), rel=1e-12)
    assert iqm["ci_low"] <= iqm["iqm"] <= iqm["ci_high"]
    with open(out / "trials.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert [r["id"] for r in rows] == [t["id"] for t in trials]
    # a trial's final model is an agent the benchmark evaluates; its numbers are the trial's
    model = result["best"]["ppo/linear"]["model"]
    assert main(["evaluate", "--policies", model, "--suite", "nominal", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    best = next(t for t in trials if t["id"] == result["best"]["ppo/linear"]["id"])
    assert data["results"][0]["metrics"]["return_mean"] == \
        best["benchmark"]["nominal"]["return_mean"]
    # the sweep is there: a second run says so instead of writing over it
    assert main(["sweep", str(SHIPPED), *TINY, "--out", str(out)]) == 2
    assert "already holds the sweep 'shipped'" in capsys.readouterr().err


@pytest.mark.training
@pytest.mark.optional
@pytest.mark.slow
def test_a_failed_trial_is_reported_and_resumed_from_its_checkpoint(ray_session, tmp_path,
                                                                    capsys):
    # a learning rate of 1e30: the first updates make the policy's spread infinite, which
    # torch refuses in the next rollout, after the trial's first checkpoints
    sweep = {"name": "fails", "evaluation": {"episodes": 2, "evaluations": 4, "groups":
                                             ["nominal"], "group_episodes": 1},
             "grids": [{"algo": "ppo", "seed": 0, "timesteps": 1024, "n_envs": 4,
                        "overrides": {"n_steps": 64, "batch_size": 64, "n_epochs": 1}},
                       {"algo": "ppo", "seed": 0, "timesteps": 1024, "n_envs": 4,
                        "overrides": {"n_steps": 64, "batch_size": 64, "n_epochs": 1,
                                      "learning_rate": 1e30}}]}
    path = tmp_path / "fails.yml"
    path.write_text(yaml.safe_dump(sweep))
    out, storage = tmp_path / "out", tmp_path / "elsewhere"  # Tune's experiment elsewhere
    assert main(["sweep", str(path), "--out", str(out), "--storage", str(storage),
                 "--json"]) == 0
    captured = capsys.readouterr()
    result = json.loads(captured.out)
    good, bad = result["trials"]
    assert good["status"] == "done" and bad["status"] == "error"
    assert bad["error"].startswith("ValueError: Expected parameter scale")
    assert "\n" not in bad["error"]
    assert bad["learning_curve"][0]["timesteps"] == 0 and bad["model"] is None
    assert "1 of 2 trials did not finish" in captured.err and "--resume" in captured.err
    assert list(result["best"]) == ["ppo/default"]
    assert result["iqm"][1]["failed"] == 1 and result["iqm"][1]["iqm"] is None  # (NaN)
    # --resume retries the failed trial from its last checkpoint (it fails the same way)
    assert main(["sweep", str(path), "--out", str(out), "--storage", str(storage), "--resume",
                 "--json"]) == 0
    again = json.loads(capsys.readouterr().out)
    assert [t["status"] for t in again["trials"]] == ["done", "error"]
    assert json.loads((out / "sweep.json").read_text()) == again
    state = json.loads((storage / "fails" / bad["id"] / "resume" / "state.json").read_text())
    assert state["timesteps"] > 0 and state["evaluations"][0]["timesteps"] == 0
    assert again["trials"][0]["metric"] == good["metric"]  # the finished one is not rerun


DAGGER_SWEEP = ROOT / "agents" / "sweeps" / "dagger.yml"


def test_the_dagger_sweep_is_the_manifest_s_distillations():
    trials = expand(load_sweep(DAGGER_SWEEP))
    assert [(t["algo"], t["env"], t["seed"]) for t in trials] == [
        ("dagger", "vrd", 0), ("dagger", "vrd", 1), ("dagger", "vrd", 2),
        ("dagger", "linear", 0), ("dagger", "linear", 1), ("dagger", "linear", 2)]
    # DAgger's settings are the distillation's arguments, not rl-zoo3 hyperparameters
    assert trials[0]["dagger"] == {"iterations": 10, "epochs": 16, "decisions": 256,
                                   "teacher_delay": 4, "deadband_quantile": 0.99}
    assert trials[3]["dagger"]["deadband_quantile"] == 1.0
    assert "deadband_quantile" not in trials[0]["hyperparams"]
    assert all(t["timesteps"] == 10 * 256 * 64 for t in trials)  # iterations x decisions x landers
    # a budget sets the decisions per iteration to fit it
    tiny = expand(load_sweep(DAGGER_SWEEP), timesteps=2048)
    assert tiny[0]["dagger"]["decisions"] == 3 and tiny[0]["timesteps"] == 10 * 3 * 64
    with pytest.raises(SweepError, match=r"overrides.teacher_delay: a setting of DAgger"):
        parse_sweep({"grids": [{"algo": "ppo", "overrides": {"teacher_delay": 4}}]})


@pytest.mark.training
@pytest.mark.optional
@pytest.mark.slow
def test_a_dagger_trial_runs_on_ray_and_reports_its_iterations(ray_session, tmp_path, capsys):
    data = yaml.safe_load(DAGGER_SWEEP.read_text())
    data["grids"] = [{**data["grids"][1], "seed": [0], "overrides": {
        **data["grids"][1]["overrides"], "iterations": 2, "epochs": 2}}]
    data["evaluation"]["groups"] = ["nominal"]
    sweep = tmp_path / "dagger.yml"
    sweep.write_text(yaml.safe_dump(data))
    out = tmp_path / "sweep"
    assert main(["sweep", str(sweep), "--timesteps", "256", "--eval-episodes", "2",
                 "--group-episodes", "2", "--out", str(out), "--json"]) == 0
    (trial,) = json.loads(capsys.readouterr().out)["trials"]
    assert trial["status"] == "done" and trial["algo"] == "dagger"
    # iterations 0, 1, 2 and the student with its deadband (the same budget)
    assert [p["timesteps"] for p in trial["learning_curve"]] == [0, 128, 256]
    assert trial["metric"] == trial["eval"]["return_mean"]
    assert math.isfinite(trial["benchmark"]["nominal"]["return_mean"])
    run = json.loads((Path(trial["model"]) / "run.json").read_text())
    assert run["method"] == "dagger" and run["dagger"]["iterations"] == 2
