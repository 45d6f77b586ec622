"""Training: the rl-zoo3-format YAML files, and PPO and SAC trained, saved, loaded, evaluated."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from vrd_gym import ENV_ID, PLANAR_ENV_ID
from vrd_gym.benchmark import SUITE, evaluate
from vrd_gym.cli import main
from vrd_gym.envs import EnvConfig
from vrd_gym.envs.planar import PlanarEnvConfig
from vrd_gym.policies import AgentPolicy, ResidualPolicy, load_agent, make_policy, rollout
from vrd_gym.policies.agent import shipped_agents

ROOT = Path(__file__).resolve().parent.parent
if str(ROOT) not in sys.path:  # the agents package lives at the repository root
    sys.path.insert(0, str(ROOT))

from agents.distil import KnownMassTeacher, distil  # noqa: E402
from agents.train import (  # noqa: E402
    EVAL_SEED,
    TrainConfig,
    algorithm_class,
    load_hyperparams,
    parse_env_kwargs,
    prepare,
    residual_spec,
    train,
)
from experiments.agent_seeds import markdown as seeds_markdown  # noqa: E402
from experiments.agent_seeds import run as seeds_run  # noqa: E402
from experiments.policy_envelope import main as envelope  # noqa: E402

HYPERPARAMS = ROOT / "agents" / "hyperparams"


def test_the_residual_yaml_names_its_law_inside_the_frame_skip():
    parts = prepare(load_hyperparams(HYPERPARAMS / "ppo-residual.yml"))
    assert parts["action_repeat"] == 4 and parts["frame_stack"] == 4
    assert parts["residual"]["base"] == "vrd_gym.policies.heuristics:ConstantForce"
    spec = residual_spec(parts["residual"]["base"], parts["residual"]["scale"])
    assert spec["base"] == "constant-force" and spec["kwargs"] == {}  # the registered name
    assert residual_spec("constant-force", [2.0, 0.0])["entry_point"] == spec["entry_point"]
    with pytest.raises(ValueError, match="unknown policy"):
        residual_spec("no-such-law")
    with pytest.raises(ValueError, match="scale"):
        residual_spec("constant-force", [-1.0, 0.0])
    with pytest.raises(ValueError, match="first entry"):
        prepare({"n_timesteps": 1, "env_wrapper": [
            {"rl_zoo3.wrappers.FrameSkip": {"skip": 4}},
            {"vrd_gym.policies.residual.ResidualWrapper": {}}]})


@pytest.mark.parametrize("algo", ["ppo", "sac"])
def test_the_yaml_files_are_in_rl_zoo3_format(algo):
    data = yaml.safe_load((HYPERPARAMS / f"{algo}.yml").read_text())
    assert list(data) == [ENV_ID]
    hp = data[ENV_ID]
    assert {"n_envs", "n_timesteps", "policy", "normalize", "env_kwargs"} <= set(hp)
    assert hp["policy"] == "MlpPolicy" and hp["env_kwargs"]["domain"] == "table5"
    parts = prepare(load_hyperparams(HYPERPARAMS / f"{algo}.yml"))
    assert parts["normalize"] == {"norm_obs": True, "norm_reward": False,
                                  "gamma": hp["gamma"]}
    assert parts["action_repeat"] == 4 and parts["n_timesteps"] == int(hp["n_timesteps"])
    assert "env_kwargs" not in parts["algo_kwargs"] and "n_envs" not in parts["algo_kwargs"]


def test_command_line_helpers():
    assert parse_env_kwargs(["domain:table5", "drop_height:(0.2, 0.8)", "c_max:0.3"]) == {
        "domain": "table5", "drop_height": (0.2, 0.8), "c_max": 0.3}
    with pytest.raises(ValueError, match="key:value"):
        parse_env_kwargs(["domain"])
    parts = prepare({"n_timesteps": 1e3, "learning_rate": "lin_1e-3",
                     "policy_kwargs": "dict(net_arch=[8])"})
    assert parts["algo_kwargs"]["learning_rate"](0.5) == pytest.approx(5e-4)
    assert parts["algo_kwargs"]["policy_kwargs"] == {"net_arch": [8]}
    with pytest.raises(ValueError, match="not supported"):
        prepare({"n_timesteps": 1, "env_wrapper": "some.module.Wrapper"})


sb3 = pytest.importorskip("stable_baselines3")
import torch  # noqa: E402 (with stable-baselines3)


@pytest.fixture(autouse=True)
def _one_torch_thread():
    torch.set_num_threads(1)


def _small_config(tmp_path: Path, algo: str) -> Path:
    """The shipped file with fewer landers (and SAC's learning starting early)."""
    data = yaml.safe_load((HYPERPARAMS / f"{algo}.yml").read_text())
    hp = data[ENV_ID]
    hp["n_envs"] = 4
    if algo == "ppo":
        hp.update(n_steps=256, batch_size=256)
    else:
        hp.update(learning_starts=200, buffer_size=10_000, batch_size=64)
    path = tmp_path / f"{algo}.yml"
    path.write_text(yaml.safe_dump(data))
    return path


@pytest.mark.training
@pytest.mark.optional
@pytest.mark.parametrize("algo", ["ppo", "sac"])
def test_train_save_load_evaluate(tmp_path, algo, capsys):
    result = train(TrainConfig(algo, hyperparams_file=_small_config(tmp_path, algo),
                               timesteps=2048, seed=1, out=tmp_path / "final",
                               log_dir=tmp_path / "runs", eval_freq=1024, eval_episodes=4,
                               progress_bar=False, verbose=0))
    out = result.out
    assert [r["timesteps"] for r in result.evaluations][0] == 0
    assert result.final_eval == result.info["final_eval"]
    for name in ("model.zip", "vecnormalize.pkl", "run.json", "learning_curve.png",
                 "evaluations.csv"):
        assert (out / name).stat().st_size > 0, name
    run = json.loads((out / "run.json").read_text())
    assert run["algo"] == algo and run["seed"] == 1 and run["timesteps"] >= 2048
    assert run["env_steps"] == run["timesteps"] * run["action_repeat"]
    assert run["wall_time_s"] > 0 and run["env_kwargs"]["domain"] == "table5"
    assert list((tmp_path / "runs" / "tensorboard").iterdir())
    assert list((tmp_path / "runs" / f"{algo}_seed1" / "checkpoints").iterdir())

    agent = load_agent(out, name=f"tiny-{algo}")
    assert agent.kind == "agent" and agent.action_repeat == 4
    assert agent.frame_stack == (4 if algo == "ppo" else 1)
    ev = evaluate([agent], [SUITE["nominal"], SUITE["table5"]], episodes=3)
    for r in ev.results:
        assert np.isfinite(r.metrics["return_mean"]) and r.policy == f"tiny-{algo}"
    assert main(["evaluate", "--policies", str(out), "--suite", "nominal", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["results"][0]["kind"] == "agent"
    assert data["results"][0]["metrics"]["return_mean"] == pytest.approx(
        ev.result(f"tiny-{algo}", "nominal").metrics["return_mean"])


@pytest.mark.training
@pytest.mark.optional
def test_a_residual_agent_trains_and_the_benchmark_reproduces_its_evaluation(tmp_path):
    """agents.train --residual: the saved folder loads as the law plus the correction, and a
    rollout of it on the periodic evaluation's landings gives the last evaluation's return."""
    # local: the module-level name main is vrd_gym.cli's
    from agents.train import EVAL_SEED, main  # noqa: PLC0415

    out = tmp_path / "final"
    assert main(["--algo", "ppo", "--config", str(_small_config(tmp_path, "ppo")),
                 "--residual", "constant-force", "--residual-scale", "2.0", "0.0",
                 "--timesteps", "1024", "--eval-freq", "1024", "--eval-episodes", "4",
                 "--out", str(out), "--log-dir", str(tmp_path / "runs"), "--no-progress",
                 "--no-tensorboard", "-v", "0"]) == 0
    run = json.loads((out / "run.json").read_text())
    assert run["residual"]["base"] == "constant-force" and run["residual"]["scale"] == [2.0, 0.0]
    assert run["cpu_time_s"] > 0 and set(run["eval"]["heuristics"]) >= {"constant-force"}
    agent = load_agent(out, name="tiny-residual")
    assert isinstance(agent, ResidualPolicy) and agent.base.name == "constant-force"
    again = rollout(agent, EnvConfig(**run["env_kwargs"]), n_episodes=4, seed=EVAL_SEED)
    assert again.returns.mean() == pytest.approx(run["final_eval"]["return_mean"], abs=1e-12)


def test_algorithms_by_name():
    assert algorithm_class("PPO").__name__ == "PPO"
    assert algorithm_class("sac").__name__ == "SAC"
    pytest.importorskip("sb3_contrib")
    assert algorithm_class("tqc").__name__ == "TQC"
    assert algorithm_class("CrossQ").__name__ == "CrossQ"
    with pytest.raises(ValueError, match="algo = 'nope' is not a stable-baselines3"):
        algorithm_class("nope")
    with pytest.raises(ValueError, match="recurrent policies are not supported"):
        algorithm_class("recurrentppo")
    with pytest.raises(ValueError, match="no hyperparameters for algo 'tqc'"):
        TrainConfig("tqc").resolved_hyperparams()
    hp = TrainConfig("ppo", overrides={"gamma": 0.9}).resolved_hyperparams()
    assert hp["gamma"] == 0.9 and hp["n_envs"] == 16


@pytest.mark.training
@pytest.mark.optional
def test_dagger_distils_the_teacher_into_a_loadable_residual(tmp_path):
    data = yaml.safe_load((HYPERPARAMS / "ppo-residual.yml").read_text())
    data[ENV_ID]["n_envs"] = 4
    config = tmp_path / "ppo-residual.yml"
    config.write_text(yaml.safe_dump(data))
    out = distil(config=config, iterations=2, decisions=32, epochs=2, eval_episodes=3,
                 out=tmp_path / "dagger", verbose=0)
    run = json.loads((out / "run.json").read_text())
    assert run["method"] == "dagger" and run["dagger"]["labelled_decisions"] == 2 * 32 * 4
    assert isinstance(load_agent(out), ResidualPolicy)
    # the teacher is the law with each landing's own mass: the law itself at the design's mass
    cfg = EnvConfig(domain="nominal")
    assert rollout(KnownMassTeacher(), cfg).returns[0] == \
        rollout(make_policy("constant-force"), cfg).returns[0]
    heavy = EnvConfig(domain={"lander_mass_kg": 1.8})
    assert rollout(KnownMassTeacher(), heavy).returns[0] > \
        rollout(make_policy("constant-force"), heavy).returns[0]


@pytest.mark.training
@pytest.mark.optional
def test_dagger_on_the_linear_leg_distils_its_own_law(tmp_path):
    data = yaml.safe_load((HYPERPARAMS / "dagger-mass-linear.yml").read_text())
    data[ENV_ID]["n_envs"] = 4
    config = tmp_path / "dagger-mass-linear.yml"
    config.write_text(yaml.safe_dump(data))
    out = distil(config=config, iterations=2, decisions=16, epochs=2, eval_episodes=3,
                 out=tmp_path / "dagger", verbose=0)
    run = json.loads((out / "run.json").read_text())
    assert run["teacher"]["spring"] == "linear" == run["env_kwargs"]["spring"]
    agent = load_agent(out)
    assert isinstance(agent, ResidualPolicy) and agent.env_overrides["spring"] == "linear"
    with pytest.raises(ValueError, match="spring = 'vrd'"):
        distil(config=config, iterations=1, decisions=1, env_kwargs={"spring": "vrd"},
               out=tmp_path / "bad", verbose=0)
    # the linear leg's teacher at the design's mass is its law, told a heavy mass better
    cfg = EnvConfig(spring="linear")
    law = make_policy("constant-force-linear")
    teacher = KnownMassTeacher(spring="linear")
    assert rollout(teacher, cfg).returns[0] == rollout(law, cfg).returns[0]
    heavy = EnvConfig(spring="linear", domain={"lander_mass_kg": 1.8})
    assert rollout(KnownMassTeacher(spring="linear"), heavy).returns[0] > \
        rollout(law, heavy).returns[0]


@pytest.mark.training
@pytest.mark.optional
def test_a_run_checkpoints_and_resumes(tmp_path):
    """The periodic evaluation hands out a checkpoint; a run resumed from it goes on to the
    same budget with its evaluations so far (and a sb3-contrib algorithm trains too)."""
    pytest.importorskip("sb3_contrib")
    hp = yaml.safe_load((HYPERPARAMS / "sac.yml").read_text())[ENV_ID]
    hp.update(n_envs=2, learning_starts=64, buffer_size=2000, batch_size=32)
    config = TrainConfig("tqc", hyperparams=hp, timesteps=256, seed=2, eval_freq=128,
                         eval_episodes=2, out=tmp_path / "first", log_dir=tmp_path / "runs",
                         progress_bar=False, tensorboard=False)
    seen = []

    def on_evaluation(row, save):
        seen.append(row["timesteps"])
        if row["timesteps"] == 128:
            save(tmp_path / "ckpt")

    first = train(config, on_evaluation=on_evaluation)
    assert seen == [0, 128, 256] and first.info["timesteps"] == 256
    assert {"model.zip", "vecnormalize.pkl", "replay_buffer.pkl", "state.json"} <= {
        p.name for p in (tmp_path / "ckpt").iterdir()}
    again = train(config.__class__(**{**config.__dict__, "out": tmp_path / "second"}),
                  resume=tmp_path / "ckpt")
    assert [r["timesteps"] for r in again.evaluations] == [0, 128, 256]
    np.testing.assert_equal(again.evaluations[:2], first.evaluations[:2])  # from the checkpoint
    assert again.info["timesteps"] == 256 and again.info["resumed"] is True
    assert json.loads((tmp_path / "second" / "run.json").read_text())["algo"] == "tqc"

    agent = load_agent(tmp_path / "second")  # an sb3-contrib model loads as any other
    assert type(agent.model).__name__ == "TQC" and agent.name == "second"
    np.testing.assert_array_equal(rollout(agent, n_episodes=2).returns,
                                  rollout(again.policy, n_episodes=2).returns)


@pytest.mark.optional
def test_the_agent_holds_its_action_between_decisions(tmp_path):
    class Counter:
        calls = 0

        def predict(self, obs, deterministic=True):
            Counter.calls += 1
            return np.full((len(obs), 2), float(Counter.calls)), None

    agent = AgentPolicy(Counter(), action_repeat=3, frame_stack=2)
    agent.reset(2)
    actions = [agent.act(np.ones((2, 9), np.float32))[0, 0] for _ in range(7)]
    assert actions == [1, 1, 1, 2, 2, 2, 3]
    assert agent._stack.shape == (2, 18)


@pytest.mark.training
@pytest.mark.optional
@pytest.mark.slow
def test_rl_zoo3_trains_with_the_yaml(tmp_path):
    pytest.importorskip("rl_zoo3")
    cmd = [sys.executable, "-m", "rl_zoo3.train", "--algo", "ppo", "--env", ENV_ID,
           "--gym-packages", "vrd_gym", "-n", "2000", "--conf-file",
           str(HYPERPARAMS / "ppo.yml"), "-f", str(tmp_path), "--eval-freq", "-1",
           "--seed", "0", "--n-eval-envs", "1"]
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=300, cwd=ROOT)
    assert done.returncode == 0, done.stderr[-2000:]
    assert list(tmp_path.glob("ppo/*/vrd_gym-VRDLander-v0.zip"))


def test_the_planar_residual_yaml_names_its_law_inside_the_frame_skip():
    hp = prepare(load_hyperparams(HYPERPARAMS / "ppo-planar-residual.yml", PLANAR_ENV_ID))
    assert hp["action_repeat"] == 4 and hp["frame_stack"] == 4
    assert hp["residual"]["base"] == "vrd_gym.policies.planar:PlanarLevelling"
    assert hp["residual"]["scale"] == [1.0, 0.0, 1.0, 0.0]
    PlanarEnvConfig(**hp["env_kwargs"])  # a valid planar domain
    with pytest.raises(ValueError, match="no hyperparameters"):
        load_hyperparams(HYPERPARAMS / "ppo-planar-residual.yml", ENV_ID)


def test_an_unknown_env_id_is_one_clear_error():
    with pytest.raises(ValueError, match="env_id = 'nope'"):
        train(TrainConfig("ppo", env_id="nope"))


@pytest.mark.training
@pytest.mark.optional
def test_a_planar_residual_agent_trains_and_reproduces_its_evaluation(tmp_path):
    """agents.train --env-id vrd_gym/VRDPlanarLander-v0 with the planar residual file: the
    saved folder loads as planar-levelling plus the correction, and a rollout of it on the
    periodic evaluation's landings gives the last evaluation's return."""
    from agents.train import main  # noqa: PLC0415 - the module's own main is vrd_gym.cli's

    data = yaml.safe_load((HYPERPARAMS / "ppo-planar-residual.yml").read_text())
    data[PLANAR_ENV_ID].update(n_envs=4, n_steps=128, batch_size=256)
    config = tmp_path / "planar.yml"
    config.write_text(yaml.safe_dump(data))
    out = tmp_path / "final"
    assert main(["--algo", "ppo", "--env-id", PLANAR_ENV_ID, "--config", str(config),
                 "--timesteps", "512", "--eval-freq", "512", "--eval-episodes", "2",
                 "--out", str(out), "--log-dir", str(tmp_path / "runs"), "--no-progress",
                 "--no-tensorboard", "-v", "0"]) == 0
    run = json.loads((out / "run.json").read_text())
    assert run["env_id"] == PLANAR_ENV_ID and run["timesteps"] >= 512
    assert run["residual"]["scale"] == [1.0, 0.0, 1.0, 0.0]
    assert set(run["eval"]["heuristics"]) == {"planar-constant-force", "planar-levelling",
                                              "planar-constant-force-locked"}
    agent = load_agent(out, name="tiny-planar")
    assert isinstance(agent, ResidualPolicy) and agent.base.name == "planar-levelling"
    again = rollout(agent, PlanarEnvConfig(**run["env_kwargs"]), n_episodes=2, seed=EVAL_SEED,
                    env=PLANAR_ENV_ID)
    assert again.returns.mean() == pytest.approx(run["final_eval"]["return_mean"], abs=1e-12)
    # the seeds' study and the envelope take the planar agent's folder
    res = seeds_run({"tiny": [out]}, episodes=2, env="planar", groups="slopes")
    [row] = res["rows"]
    assert row["scenario"] == "slopes" and row["heuristic"].startswith("planar-")
    assert np.isfinite(row["difference"]) and res["picks"] == {"tiny": "tiny/seed0"}
    env = envelope(["--grid", "2", "--out", str(tmp_path / "env"), "--policies",
                    f"planar-passive-vrd,{out}", "--json"])
    assert list(env["policies"]) == ["planar-passive-vrd", tmp_path.name]  # RUN/final: RUN


def test_shipped_agents_are_found_for_their_own_environment(tmp_path):
    """An agents folder holding a lander agent (no env_id in run.json: the lander's) and a
    planar one: each environment's evaluation finds its own only."""
    for name, info in {"lander": {}, "planar": {"env_id": PLANAR_ENV_ID}}.items():
        (tmp_path / name).mkdir()
        (tmp_path / name / "model.zip").write_bytes(b"x")
        (tmp_path / name / "run.json").write_text(json.dumps(info))
    assert list(shipped_agents(tmp_path)) == ["lander", "planar"]
    assert list(shipped_agents(tmp_path, ENV_ID)) == ["lander"]
    assert list(shipped_agents(tmp_path, PLANAR_ENV_ID)) == ["planar"]


def test_agent_seeds_markdown_says_exact_for_a_one_landing_group():
    row = {"agent": "v/seed0", "train_eval": -1.0, "scenario": "nominal", "heuristic": "h",
           "difference": 0.0, "n_pairs": 1, "ci_low": math.nan, "ci_high": math.nan,
           "verdict": "level with"}
    summary = {"variant": "v", "scenario": "nominal", "seeds": 1, "iqm": 0.0,
               "ci_low": math.nan, "ci_high": math.nan, "seeds_ci_low": 0.0,
               "seeds_ci_high": 0.0, "per_seed": [0.0]}
    text = "\n".join(seeds_markdown({"rows": [row], "iqm": [summary], "picks": {"v": "v/seed0"}}))
    assert "nan" not in text
    assert "| exact |" in text
