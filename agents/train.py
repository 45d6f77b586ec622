"""Train a stable-baselines3 agent (PPO, SAC, or any SB3 / sb3-contrib algorithm) on the VRD lander.

    python -m agents.train --algo ppo
    python -m agents.train --algo sac --timesteps 200000 --seed 3
    python -m agents.train --algo ppo --env-kwargs domain:nominal drop_height:0.5 --out runs/mine

From Python, one run is a :class:`TrainConfig` and :func:`train` returns a :class:`TrainResult`
(``train(TrainConfig("ppo", seed=1))``); the command line and the sweeps (``agents.sweep``,
``vrd-gym sweep``) both go through it.

The hyperparameters come from ``agents/hyperparams/{algo}.yml`` (or ``--config FILE``), in the
format rl-zoo3 reads: one entry per environment id with ``n_envs``, ``n_timesteps``, ``policy``,
``normalize``, ``env_kwargs``, ``policy_kwargs`` and the algorithm's keyword arguments
(``lin_<value>`` for a linear schedule) and ``env_wrapper``, of which the batched trainer
understands rl-zoo3's ``rl_zoo3.wrappers.FrameSkip`` (the agent decides every ``skip`` control
steps and the action is held in between: :class:`ActionRepeat`). The landers run on the batched
stable-baselines3 adapter (:func:`vrd_gym.sb3.make_vec_env`, every lander stepped by one
compiled call), behind ``VecNormalize`` when ``normalize`` asks for it. ``n_timesteps`` counts
the agent's decisions (with a frame skip of k, k control steps each), as in rl-zoo3.

During training: the progress bar, TensorBoard logs (``--log-dir``, default ``runs/``), a
periodic evaluation on a fixed, seeded set of landings of the training domain that logs the
paper's metrics (``eval/return_mean``, ``eval/peak_over_best_mean``, ``eval/eta_E_eff_mean``,
``eval/rebound_height_mean``, ``eval/bottom_out_rate``, ``eval/settle_time_mean``, ...) and
writes them to ``evaluations.csv``, and checkpoints (model and normalisation statistics). At the
end the model is saved to ``--out`` as ``model.zip`` with ``vecnormalize.pkl``, a ``run.json``
(the exact command, seed, timesteps, wall time, hyperparameters, versions) and the learning
curve ``learning_curve.png``; ``vrd-gym evaluate --policies DIR`` evaluates it.
"""

from __future__ import annotations

import argparse
import ast
import csv
import json
import math
import platform
import resource
import shlex
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml

import vrd_gym
from vrd_gym import ENV_ID, PLANAR_ENV_ID
from vrd_gym.benchmark import episode_records, summarise
from vrd_gym.benchmark.stats import planar_episode_records
from vrd_gym.envs import EnvConfig
from vrd_gym.envs.planar import PlanarEnvConfig
from vrd_gym.jsonsafe import json_safe
from vrd_gym.policies import (
    REGISTRY,
    AgentPolicy,
    ConstantPolicy,
    Policy,
    ResidualPolicy,
    make_policy,
    rollout,
)
from vrd_gym.policies import policy_names as registered_policies
from vrd_gym.policies.agent import AGENT_ENV_KEYS
from vrd_gym.policies.residual import DEFAULT_BASE, make_base, residual_scale, residual_vec_env
from vrd_gym.sb3 import make_planar_vec_env, make_vec_env

HYPERPARAMS_DIR = Path(__file__).resolve().parent / "hyperparams"
#: The algorithms with a hyperparameter file here (any other takes a file of its own).
ALGOS = ("ppo", "sac")
#: The evaluation during training uses seeds from here on, apart from the benchmark's.
EVAL_SEED = 900_000


#: What training needs of each environment: its configuration class, its batched
#: stable-baselines3 adapter and the per-episode records of its last-step infos.
ENVIRONMENTS: dict[str, tuple[type, Callable[..., Any], Callable[..., Any]]] = {
    ENV_ID: (EnvConfig, make_vec_env, episode_records),
    PLANAR_ENV_ID: (PlanarEnvConfig, make_planar_vec_env, planar_episode_records),
}


def environment(env_id: str) -> tuple[type, Callable[..., Any], Callable[..., Any]]:
    """``(config class, make_vec_env, records)`` of ``env_id``; ValueError for another id."""
    if env_id not in ENVIRONMENTS:
        raise ValueError(f"env_id = {env_id!r} is not one of {', '.join(ENVIRONMENTS)}")
    return ENVIRONMENTS[env_id]


# ------------------------------------------------------------------- hyperparameters --
def load_hyperparams(path: str | Path, env_id: str = ENV_ID) -> dict[str, Any]:
    """The entry for ``env_id`` of an rl-zoo3-format YAML file (a copy)."""
    with open(path) as fh:
        data = yaml.safe_load(fh)
    if not isinstance(data, dict):
        raise ValueError(f"{path}: expected a mapping of environment ids to hyperparameters")
    if env_id in data:
        entry = data[env_id]
    elif "default" in data:
        entry = data["default"]
    else:
        raise ValueError(f"{path}: no hyperparameters for {env_id!r} (and no 'default' entry)")
    return dict(entry)


def _schedule(value: Any) -> Any:
    """rl-zoo3's ``lin_<initial>`` strings become a linear schedule to 0."""
    if isinstance(value, str) and value.startswith("lin_"):
        initial = float(value[4:])
        return lambda progress_remaining: progress_remaining * initial
    if isinstance(value, str):
        raise ValueError(f"unknown schedule {value!r}: use a number or lin_<initial value>")
    return value


def _eval_kwargs(text: str) -> dict[str, Any]:
    """``policy_kwargs`` written as Python, as rl-zoo3 allows (``dict(net_arch=[64, 64])``)."""
    from torch import nn  # noqa: PLC0415

    value = eval(text, {"__builtins__": {}}, {"dict": dict, "nn": nn})  # noqa: S307
    if not isinstance(value, dict):
        raise ValueError(f"policy_kwargs must give a dict; got {text!r}")
    return value


def prepare(hyperparams: dict[str, Any]) -> dict[str, Any]:
    """Split an rl-zoo3 entry into its parts.

    Returns a dict with ``n_envs``, ``n_timesteps``, ``normalize`` (keyword arguments of
    ``VecNormalize`` or None), ``env_kwargs``, ``policy``, ``action_repeat`` (a ``FrameSkip``'s
    skip), ``frame_stack``, ``residual`` (the arguments of a ``ResidualWrapper`` entry of
    ``env_wrapper``, or None) and ``algo_kwargs`` (the rest, ready for the algorithm's
    constructor).
    """
    hp = dict(hyperparams)
    out: dict[str, Any] = {
        "n_envs": int(hp.pop("n_envs", 1)),
        "n_timesteps": int(float(hp.pop("n_timesteps"))),
        "policy": hp.pop("policy", "MlpPolicy"),
        "env_kwargs": dict(hp.pop("env_kwargs", None) or {}),
    }
    norm = hp.pop("normalize", False)
    if isinstance(norm, str):
        norm = ast.literal_eval(norm) if norm.strip().startswith("{") else eval(  # noqa: S307
            norm, {"__builtins__": {}}, {"dict": dict, "True": True, "False": False})
    if norm is True:
        norm = {}
    if isinstance(norm, dict) and "gamma" in hp:
        norm = {**norm, "gamma": hp["gamma"]}
    out["normalize"] = norm if isinstance(norm, dict) else None
    out["action_repeat"], out["residual"] = _wrappers(hp.pop("env_wrapper", None))
    out["frame_stack"] = int(hp.pop("frame_stack", None) or 1)
    if isinstance(hp.get("policy_kwargs"), str):
        hp["policy_kwargs"] = _eval_kwargs(hp["policy_kwargs"])
    for key in ("learning_rate", "clip_range", "clip_range_vf"):
        if key in hp:
            hp[key] = _schedule(hp[key])
    if isinstance(hp.get("train_freq"), list):
        hp["train_freq"] = tuple(hp["train_freq"])
    out["algo_kwargs"] = hp
    return out


def _wrappers(wrappers: Any) -> tuple[int, dict[str, Any] | None]:
    """The ``skip`` of an ``rl_zoo3.wrappers.FrameSkip`` entry of ``env_wrapper`` (1 if none)
    and the arguments of a ``vrd_gym.policies.residual.ResidualWrapper`` entry (None if none),
    which must come first (the law acts at every control step, inside the frame skip)."""
    if wrappers is None:
        return 1, None
    skip = 1
    residual: dict[str, Any] | None = None
    entries = wrappers if isinstance(wrappers, list) else [wrappers]
    for k, entry in enumerate(entries):
        name, kwargs = (next(iter(entry.items())) if isinstance(entry, dict) else (entry, {}))
        kind = name.split(".")[-1]
        if kind == "ResidualWrapper":
            if k != 0:
                raise ValueError("env_wrapper: the ResidualWrapper must be the first entry "
                                 "(inside the FrameSkip: the law acts at every control step)")
            residual = dict(kwargs or {})
            continue
        if kind != "FrameSkip":
            raise ValueError(f"env_wrapper {name!r} is not supported by agents.train (only "
                             "rl_zoo3.wrappers.FrameSkip and vrd_gym.policies.residual."
                             "ResidualWrapper); use python -m rl_zoo3.train for it")
        skip = int((kwargs or {}).get("skip", 4))
        if skip < 1:
            raise ValueError(f"FrameSkip skip = {skip!r} must be at least 1")
    return skip, residual


def residual_spec(base: str = DEFAULT_BASE, scale: Any = 1.0, observe_base: bool = False,
                  base_kwargs: dict[str, Any] | None = None,
                  mode: str = "action", deadband: float = 0.0) -> dict[str, Any]:
    """A residual's description as ``run.json`` keeps it: the law (a registered name such as
    ``constant-force``, or an entry point ``module:attr`` with ``base_kwargs``) as its entry
    point and arguments, the bound of the correction per component, ``observe_base``,
    ``mode`` (``action`` or ``parameter``) and ``deadband`` (see
    :mod:`vrd_gym.policies.residual`). ValueError for an unknown name, mode or a bad bound."""
    if ":" in base:
        name, entry, kwargs = base, base, dict(base_kwargs or {})
        for registered, spec in REGISTRY.items():
            if spec.entry_point == base and dict(spec.kwargs) == kwargs:
                name = registered
                break
    elif base in REGISTRY:
        spec = REGISTRY[base]
        name, entry, kwargs = base, spec.entry_point, {**spec.kwargs, **(base_kwargs or {})}
    else:
        raise ValueError(f"--residual: unknown policy {base!r}; valid: "
                         f"{', '.join(registered_policies('heuristics'))} or module:attr")
    scale_list = [float(x) for x in np.atleast_1d(np.asarray(scale, dtype=np.float64))]
    residual_scale(scale_list, 2 if len(scale_list) == 1 else len(scale_list))  # validates
    ResidualPolicy(make_base(entry, kwargs), ConstantPolicy([0.0]), scale_list,
                   observe_base=observe_base, mode=mode, deadband=deadband)  # validates
    return {"base": name, "entry_point": entry, "kwargs": kwargs, "scale": scale_list,
            "observe_base": bool(observe_base), "mode": mode, "deadband": float(deadband)}


def _with_residual(agent: Policy, residual: dict[str, Any] | None) -> Policy:
    if not residual:
        return agent
    base = make_base(residual["entry_point"], residual["kwargs"])
    return ResidualPolicy(base, agent, residual["scale"], observe_base=residual["observe_base"],
                          mode=residual.get("mode", "action"),
                          deadband=float(residual.get("deadband", 0.0)), name=agent.name)


def parse_env_kwargs(items: Sequence[str]) -> dict[str, Any]:
    """``key:value`` pairs (rl-zoo3's ``--env-kwargs`` syntax); values are Python literals or,
    failing that, strings."""
    out: dict[str, Any] = {}
    for item in items:
        key, sep, text = item.partition(":")
        if not sep or not key:
            raise ValueError(f"--env-kwargs expects key:value pairs; got {item!r}")
        try:
            value = ast.literal_eval(text)
        except (ValueError, SyntaxError):
            value = text
        out[key] = value
    return out


# --------------------------------------------------------------------------- training --
def action_repeat_wrapper(venv: Any, repeat: int) -> Any:
    """``venv`` with every action held for ``repeat`` control steps (rewards summed).

    The batched version of rl-zoo3's ``FrameSkip``. A lander whose episode ends within the
    repeat is reset by the adapter at once and keeps stepping its new episode with the held
    action until the repeat is over; the rewards of those steps are not lost but added to that
    lander's next transition, so every episode's rewards still add up to its return.
    """
    from stable_baselines3.common.vec_env import VecEnvWrapper  # noqa: PLC0415

    class ActionRepeat(VecEnvWrapper):
        def __init__(self, venv: Any, repeat: int):
            super().__init__(venv)
            self.repeat = int(repeat)
            self._pending = np.zeros(self.num_envs, dtype=np.float64)
            self._actions: Any = None

        def reset(self) -> Any:
            self._pending[:] = 0.0
            return self.venv.reset()

        def step_async(self, actions: Any) -> None:
            self._actions = actions

        def step_wait(self) -> Any:
            n = self.num_envs
            total = self._pending.copy()
            self._pending[:] = 0.0
            done = np.zeros(n, dtype=np.bool_)
            infos: list[dict[str, Any]] = [{} for _ in range(n)]
            obs = None
            for _ in range(self.repeat):
                self.venv.step_async(self._actions)
                obs, rew, dones, step_infos = self.venv.step_wait()
                total += np.where(done, 0.0, rew)
                self._pending += np.where(done, rew, 0.0)
                for i in np.flatnonzero(dones & ~done):
                    infos[int(i)] = step_infos[int(i)]
                done |= dones
            return obs, total.astype(np.float32), done, infos

    return ActionRepeat(venv, repeat)


def _cpu_time_s() -> float:
    """CPU time of this process and its finished children so far [s] (user + system)."""
    me = resource.getrusage(resource.RUSAGE_SELF)
    kids = resource.getrusage(resource.RUSAGE_CHILDREN)
    return me.ru_utime + me.ru_stime + kids.ru_utime + kids.ru_stime


def reference_scores(eval_kwargs: dict[str, Any], n_episodes: int,
                     names: Sequence[str] | None = None,
                     env_id: str = ENV_ID) -> dict[str, float]:
    """The mean return of the heuristics of the training leg (or of ``names``) on the
    periodic evaluation's landings (seeds from :data:`EVAL_SEED`): the bar of the learning
    curve."""
    config = environment(env_id)[0](**eval_kwargs)
    spring = config.kwargs.get("spring", "vrd")
    if names is None:
        names = [n for n in registered_policies("heuristics", env_id)
                 if make_policy(n).env_overrides.get("spring", "vrd") == spring]
    out = {}
    for name in names:
        policy = make_policy(name)
        run = rollout(policy, config, n_episodes=n_episodes, seed=EVAL_SEED, env=env_id)
        out[name] = float(np.mean(run.returns))
    return out


def _metrics_callback(eval_kwargs: dict[str, Any], n_episodes: int, eval_freq: int,
                      log_path: Path, verbose: int, action_repeat: int, frame_stack: int,
                      rows: list[dict[str, float]], elapsed_s: float,
                      on_evaluation: OnEvaluation | None, replay_buffer: bool,
                      residual: dict[str, Any] | None = None, cpu_s: float = 0.0,
                      env_id: str = ENV_ID) -> Any:
    from stable_baselines3.common.callbacks import BaseCallback  # noqa: PLC0415

    config_class, _, records = environment(env_id)
    eval_config = config_class(**eval_kwargs)
    t0 = time.perf_counter() - elapsed_s  # a resumed run's clock goes on
    cpu0 = _cpu_time_s() - cpu_s

    class LandingMetricsCallback(BaseCallback):
        """Every ``eval_freq`` steps, the deterministic policy on a fixed set of landings;
        logs the paper's metrics (not only the return), appends them to a CSV file and hands
        them, with a way to checkpoint the run, to ``on_evaluation``."""

        def __init__(self) -> None:
            super().__init__(verbose)
            self.rows = rows
            self._last = int(rows[-1]["timesteps"]) if rows else -1

        def _on_training_start(self) -> None:
            if self.num_timesteps != self._last:  # (a resumed run has this one)
                self._evaluate()

        def _on_step(self) -> bool:
            if self.num_timesteps - self._last >= eval_freq:
                self._evaluate()
            return True

        def _on_training_end(self) -> None:
            if self.num_timesteps != self._last:
                self._evaluate()

        def _evaluate(self) -> None:
            self._last = self.num_timesteps
            agent = AgentPolicy(self.model, self.model.get_vec_normalize_env(),
                                action_repeat=action_repeat, frame_stack=frame_stack)
            policy = _with_residual(agent, residual)
            run = rollout(policy, eval_config, n_episodes=n_episodes, seed=EVAL_SEED,
                          env=env_id)
            m = summarise(records(run.infos, policy.env_config(eval_config)))
            buf = self.model.ep_info_buffer
            train_return = (sum(e["r"] for e in buf) / len(buf)) if buf else float("nan")
            row = {"timesteps": self.num_timesteps, "time_s": time.perf_counter() - t0,
                   "cpu_time_s": _cpu_time_s() - cpu0, "train_return_mean": train_return,
                   **m}
            self.rows.append(row)
            for key, value in m.items():
                self.logger.record(f"eval/{key}", value)
            if self.verbose:
                print(f"eval @ {self.num_timesteps}: return {m['return_mean']:.3f}, "
                      f"peak/best {m['peak_over_best_mean']:.3f}, "
                      f"bottom-out {m['bottom_out_rate']:.2f}", file=sys.stderr)
            with open(log_path, "w", newline="") as fh:
                w = csv.DictWriter(fh, fieldnames=list(row))
                w.writeheader()
                w.writerows(self.rows)
            if on_evaluation is not None:
                on_evaluation(dict(row), lambda folder: save_checkpoint(
                    self.model, self.rows, folder, replay_buffer=replay_buffer))

    return LandingMetricsCallback()


#: ``on_evaluation(row, save)``: called after every periodic evaluation with its row (the
#: metrics, ``timesteps`` and ``time_s``) and ``save(folder)``, which writes a checkpoint of the
#: run there that ``train(..., resume=folder)`` continues from.
OnEvaluation = Callable[[dict[str, float], Callable[[Path], None]], None]


# ------------------------------------------------------------------------ checkpoints --
CHECKPOINT_STATE = "state.json"


def save_checkpoint(model: Any, rows: Sequence[dict[str, float]], folder: str | Path, *,
                    replay_buffer: bool = True) -> Path:
    """A resumable checkpoint of a run in ``folder``: ``model.zip``, ``vecnormalize.pkl``, the
    replay buffer of an off-policy algorithm (``replay_buffer.pkl``, unless
    ``replay_buffer`` is False), and ``state.json`` (the timesteps, the evaluations so far)."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    model.save(folder / "model.zip")
    norm = model.get_vec_normalize_env()
    if norm is not None:
        norm.save(str(folder / "vecnormalize.pkl"))
    if replay_buffer and getattr(model, "replay_buffer", None) is not None:
        model.save_replay_buffer(folder / "replay_buffer.pkl")
    state = {"timesteps": int(model.num_timesteps), "evaluations": list(rows),
             "elapsed_s": float(rows[-1]["time_s"]) if rows else 0.0}
    (folder / CHECKPOINT_STATE).write_text(json.dumps(json_safe(state), allow_nan=False))
    return folder


# --------------------------------------------------------------------------- training --
@dataclass
class TrainConfig:
    """Everything that defines one training run (the command line's options as data).

    ``algo`` is any stable-baselines3 or sb3-contrib algorithm for a continuous action space
    (``ppo``, ``sac``, ``td3``, ``a2c``, ``ddpg``, ``tqc``, ``trpo``, ``ars``, ``crossq``, in
    any case); ``hyperparams`` an rl-zoo3 entry (one environment id's mapping), else the one
    of ``hyperparams_file`` (default ``hyperparams/ALGO.yml``); ``timesteps`` and ``n_envs``
    override its ``n_timesteps`` and ``n_envs``, ``env_kwargs`` update its ``env_kwargs`` and
    ``overrides`` its other keys. ``eval_freq`` and ``checkpoint_freq`` count the agent's
    decisions (defaults: 20 evaluations and 4 checkpoints per run); ``eval_episodes`` seeded
    landings of the training domain each (seeds from :data:`EVAL_SEED`). ``residual``
    (:func:`residual_spec`; default: the YAML's ``ResidualWrapper`` entry, if any) trains a
    bounded correction on top of a law instead of a policy of its own. ``env_id``: the
    environment trained on (:data:`ENVIRONMENTS`: the lander, or the planar lander
    ``vrd_gym/VRDPlanarLander-v0``); the hyperparameter file's entry of that id is read.
    """

    algo: str
    hyperparams: dict[str, Any] | None = None
    hyperparams_file: str | Path | None = None
    overrides: dict[str, Any] = field(default_factory=dict)
    timesteps: int | None = None
    seed: int = 0
    env_kwargs: dict[str, Any] = field(default_factory=dict)
    n_envs: int | None = None
    out: str | Path | None = None
    log_dir: str | Path = "runs"
    eval_freq: int | None = None
    eval_episodes: int = 100
    checkpoint_freq: int | None = None
    checkpoint_replay_buffer: bool = True
    progress_bar: bool = True
    tensorboard: bool = True
    verbose: int = 0
    command: str | None = None
    residual: dict[str, Any] | None = None
    env_id: str = ENV_ID

    def resolved_hyperparams(self) -> dict[str, Any]:
        """The rl-zoo3 entry with the overrides applied (a copy)."""
        if self.hyperparams is not None:
            raw = dict(self.hyperparams)
        else:
            path = self.hyperparams_file or HYPERPARAMS_DIR / f"{self.algo.lower()}.yml"
            if not Path(path).is_file():
                raise ValueError(f"no hyperparameters for algo {self.algo!r}: {path} does not "
                                 "exist (give a hyperparameter file)")
            raw = load_hyperparams(path, self.env_id)
        raw.update(self.overrides)
        return raw


@dataclass
class TrainResult:
    """What a run produced: its output folder (``model.zip``, ``vecnormalize.pkl``,
    ``run.json``, ``evaluations.csv``, ``learning_curve.png``), its periodic evaluations, the
    contents of ``run.json`` and the trained agent as a policy (with a residual: the law
    plus the correction, a :class:`~vrd_gym.policies.ResidualPolicy`)."""

    out: Path
    evaluations: list[dict[str, float]]
    info: dict[str, Any]
    policy: Policy

    @property
    def final_eval(self) -> dict[str, float] | None:
        return self.evaluations[-1] if self.evaluations else None


def algorithm_class(name: str) -> type:
    """The stable-baselines3 or sb3-contrib algorithm called ``name`` (any case). Raises
    ValueError for an unknown one and for those the evaluation cannot run (recurrent policies:
    the agent's policy keeps no state)."""
    # stable-baselines3 (the train extra) and sb3-contrib are optional dependencies
    import stable_baselines3  # noqa: PLC0415
    from stable_baselines3.common.base_class import BaseAlgorithm  # noqa: PLC0415

    modules: list[Any] = [stable_baselines3]
    try:
        import sb3_contrib  # noqa: PLC0415
    except ImportError:
        pass
    else:
        modules.append(sb3_contrib)
    found = {n.lower(): getattr(m, n) for m in modules for n in dir(m)
             if isinstance(getattr(m, n), type) and issubclass(getattr(m, n), BaseAlgorithm)}
    cls = found.get(name.lower())
    if cls is None:
        raise ValueError(f"algo = {name!r} is not a stable-baselines3 or sb3-contrib algorithm; "
                         f"valid: {', '.join(sorted(found))}")
    if cls.__name__.startswith("Recurrent"):
        raise ValueError(f"algo = {name!r}: recurrent policies are not supported (the "
                         "evaluation's agent policy keeps no state between steps)")
    return cls


def train(config: TrainConfig, *, on_evaluation: OnEvaluation | None = None,
          resume: str | Path | None = None) -> TrainResult:
    """Train the run ``config`` defines and save it; returns what it produced.

    ``on_evaluation(row, save)`` is called after every periodic evaluation (a sweep reports
    the row and checkpoints the run with ``save(folder)``: :func:`save_checkpoint`).
    ``resume``: a checkpoint folder (:func:`save_checkpoint`) to go on from: the model, its
    normalisation statistics and replay buffer, the timesteps done and the evaluations so
    far (the run goes on to the same budget; its random draws are not those an uninterrupted
    run would have made).
    """
    import torch  # noqa: PLC0415

    torch.set_num_threads(1)  # more threads stall on small machines and gain nothing here
    from stable_baselines3.common.callbacks import CallbackList, CheckpointCallback  # noqa: PLC0415
    from stable_baselines3.common.vec_env import VecFrameStack, VecNormalize  # noqa: PLC0415

    t0 = time.perf_counter()
    c0 = _cpu_time_s()
    cfg = config
    algo = cfg.algo.lower()
    cls = algorithm_class(algo)
    config_class, make_env, _ = environment(cfg.env_id)
    if cfg.eval_episodes < 1:
        raise ValueError(f"eval_episodes = {cfg.eval_episodes!r} must be at least 1")
    raw = cfg.resolved_hyperparams()
    hp = prepare(raw)
    if cfg.timesteps is not None:
        if cfg.timesteps < 1:
            raise ValueError(f"timesteps = {cfg.timesteps!r} must be at least 1")
        hp["n_timesteps"] = int(cfg.timesteps)
    if cfg.n_envs is not None:
        if cfg.n_envs < 1:
            raise ValueError(f"n_envs = {cfg.n_envs!r} must be at least 1")
        hp["n_envs"] = int(cfg.n_envs)
    kwargs = {**hp["env_kwargs"], **(cfg.env_kwargs or {})}
    config_class(**kwargs)  # a bad environment argument fails here, before anything is built
    residual = cfg.residual
    if residual is None and hp["residual"] is not None:
        given = dict(hp["residual"])
        residual = residual_spec(given.pop("base", DEFAULT_BASE), given.pop("scale", 1.0),
                                 bool(given.pop("observe_base", False)),
                                 given.pop("base_kwargs", None), given.pop("mode", "action"),
                                 float(given.pop("deadband", 0.0)))
        if given:
            raise ValueError(f"unknown ResidualWrapper arguments {sorted(given)}")
    total = hp["n_timesteps"]
    seed = int(cfg.seed)
    run_name = f"{algo}_seed{seed}"
    log_dir = Path(cfg.log_dir)
    run_dir = log_dir / run_name
    run_dir.mkdir(parents=True, exist_ok=True)
    out = Path(cfg.out) if cfg.out is not None else run_dir / "final"
    out.mkdir(parents=True, exist_ok=True)

    venv = make_env(hp["n_envs"], seed=seed, **kwargs)
    if residual:  # the law at every control step: inside the frame skip
        venv = residual_vec_env(venv, residual["entry_point"], base_kwargs=residual["kwargs"],
                                scale=residual["scale"], observe_base=residual["observe_base"],
                                mode=residual["mode"],
                                deadband=float(residual.get("deadband", 0.0)))
    if hp["action_repeat"] > 1:
        venv = action_repeat_wrapper(venv, hp["action_repeat"])
    resume = Path(resume) if resume is not None else None
    rows: list[dict[str, float]] = []
    elapsed = cpu_done = 0.0
    if resume is not None:
        state = json.loads((resume / CHECKPOINT_STATE).read_text())
        rows = [{k: math.nan if v is None else v for k, v in r.items()}  # (NaN as null)
                for r in state["evaluations"]]
        elapsed = float(state.get("elapsed_s", 0.0))
        cpu_done = float(rows[-1].get("cpu_time_s", 0.0)) if rows else 0.0
        if (resume / "vecnormalize.pkl").is_file():
            venv = VecNormalize.load(str(resume / "vecnormalize.pkl"), venv)
            venv.training = True
    elif hp["normalize"] is not None:
        venv = VecNormalize(venv, **hp["normalize"])
    if hp["frame_stack"] > 1:  # after the normalisation, as rl-zoo3 does
        venv = VecFrameStack(venv, hp["frame_stack"])
    tb = str(log_dir / "tensorboard") if cfg.tensorboard else None
    if resume is not None:
        model = cls.load(resume / "model.zip", env=venv, device="cpu", tensorboard_log=tb)
        if (resume / "replay_buffer.pkl").is_file():
            model.load_replay_buffer(resume / "replay_buffer.pkl")
    else:
        model = cls(hp["policy"], venv, seed=seed, device="cpu",
                    verbose=max(cfg.verbose - 1, 0), tensorboard_log=tb, **hp["algo_kwargs"])

    eval_every = cfg.eval_freq or max(total // 20, 1)
    ckpt_every = cfg.checkpoint_freq or max(total // 4, 1)
    callbacks = [
        _metrics_callback(kwargs, cfg.eval_episodes, eval_every, run_dir / "evaluations.csv",
                          cfg.verbose, hp["action_repeat"], hp["frame_stack"], rows, elapsed,
                          on_evaluation, cfg.checkpoint_replay_buffer, residual, cpu_done,
                          cfg.env_id),
        # CheckpointCallback counts calls (one per step of all n_envs landers).
        CheckpointCallback(max(ckpt_every // hp["n_envs"], 1), str(run_dir / "checkpoints"),
                           name_prefix=algo, save_vecnormalize=True),
    ]
    remaining = max(total - int(model.num_timesteps), 0)
    model.learn(remaining, callback=CallbackList(callbacks), progress_bar=cfg.progress_bar,
                tb_log_name=run_name, reset_num_timesteps=resume is None)
    wall = elapsed + time.perf_counter() - t0
    cpu = cpu_done + _cpu_time_s() - c0
    # the bar, on the same landings (after the clock: not part of the training's cost)
    references = reference_scores(kwargs, cfg.eval_episodes, env_id=cfg.env_id)

    model.save(out / "model.zip")
    norm = model.get_vec_normalize_env()
    if norm is not None:
        norm.save(str(out / "vecnormalize.pkl"))
    (out / "evaluations.csv").write_text((run_dir / "evaluations.csv").read_text())
    info = {
        "algo": algo,
        "env_id": cfg.env_id,
        "command": cfg.command or f"python -m agents.train --algo {algo} --seed {seed}",
        "seed": seed,
        "timesteps": int(model.num_timesteps),
        "requested_timesteps": total,
        "wall_time_s": round(wall, 1),
        "cpu_time_s": round(cpu, 1),
        "n_envs": hp["n_envs"],
        "action_repeat": hp["action_repeat"],
        "frame_stack": hp["frame_stack"],
        "env_steps": int(model.num_timesteps) * hp["action_repeat"],
        "config": (Path(cfg.hyperparams_file).name if cfg.hyperparams_file is not None else
                   "inline" if cfg.hyperparams is not None else f"{algo}.yml"),
        "hyperparams": raw,
        "env_kwargs": kwargs,
        "residual": residual,
        "final_eval": rows[-1] if rows else None,
        "best_eval": max(rows, key=lambda r: r["return_mean"]) if rows else None,
        "eval": {"episodes": cfg.eval_episodes, "seed": EVAL_SEED, "every": eval_every,
                 "heuristics": references},
        "resumed": resume is not None,
        "versions": _versions(),
    }
    (out / "run.json").write_text(json.dumps(json_safe(info), indent=1, default=str) + "\n")
    plot_learning_curve(rows, out / "learning_curve.png",
                        _curve_title(algo, seed, kwargs, residual), hp["action_repeat"],
                        references)
    agent = AgentPolicy(model, norm, name=run_name, description=f"{algo.upper()} ({out})",
                        action_repeat=hp["action_repeat"], frame_stack=hp["frame_stack"],
                        env_overrides={k: v for k, v in kwargs.items() if k in AGENT_ENV_KEYS})
    policy = _with_residual(agent, residual)
    venv.close()
    return TrainResult(out, rows, info, policy)


def _versions() -> dict[str, str]:
    import gymnasium  # noqa: PLC0415
    import stable_baselines3  # noqa: PLC0415
    import torch  # noqa: PLC0415

    return {"python": platform.python_version(), "torch": torch.__version__,
            "stable_baselines3": stable_baselines3.__version__,
            "gymnasium": gymnasium.__version__, "vrd_gym": vrd_gym.__version__}


def plot_learning_curve(rows: Sequence[dict[str, float]], path: Path, title: str = "",
                        action_repeat: int = 1,
                        references: dict[str, float] | None = None) -> None:
    """Return, peak over best, rebound and bottom-out rate of the periodic evaluations,
    against the control steps of training (``action_repeat`` per decision of the agent), with
    the best of ``references`` (heuristics' mean returns on the same landings) as a line."""
    if not rows:
        return
    import matplotlib  # noqa: PLC0415

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # noqa: PLC0415

    x = [float(r["timesteps"]) * action_repeat / 1e6 for r in rows]
    fig, axes = plt.subplots(2, 2, figsize=(9, 6), sharex=True)
    panels = [
        ("return_mean", "return", "train_return_mean"),
        ("peak_over_best_mean", "peak deceleration / best possible", None),
        ("rebound_height_mean", "rebound height [m]", None),
        ("bottom_out_rate", "bottom-out rate", None),
    ]
    for ax, (key, label, extra) in zip(axes.flat, panels, strict=True):
        ax.plot(x, [float(r[key]) for r in rows], marker="o", ms=3,
                label="evaluation (deterministic, 100 fixed landings)")
        if extra:
            ax.plot(x, [float(r[extra]) for r in rows], alpha=0.6,
                    label="training episodes (last 100)")
            if references:
                name = max(references, key=references.__getitem__)
                ax.axhline(references[name], color="k", ls="--", lw=1,
                           label=f"{name} (same landings)")
            ax.legend(fontsize=7)
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    for ax in axes[1]:
        ax.set_xlabel("control steps of training [millions]")
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def replot(run_folder: str | Path) -> Path:
    """Redraw ``learning_curve.png`` of a saved run from its ``evaluations.csv`` and
    ``run.json``."""
    folder = Path(run_folder)
    info = json.loads((folder / "run.json").read_text())
    with open(folder / "evaluations.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    path = folder / "learning_curve.png"
    plot_learning_curve(rows, path, _curve_title(info["algo"], info["seed"], info["env_kwargs"],
                                                 info.get("residual")),
                        int(info.get("action_repeat", 1)), info.get("eval", {}).get("heuristics"))
    return path


def _curve_title(algo: str, seed: int, env_kwargs: dict[str, Any],
                 residual: dict[str, Any] | None = None) -> str:
    spring = env_kwargs.get("spring", "vrd")
    on = f", correction of {residual['base']}" if residual else ""
    return (f"{algo.upper()}{on}, seed {seed}, {spring} spring, domain "
            f"{env_kwargs.get('domain')}")


# ------------------------------------------------------------------------ command line --
def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m agents.train", description=__doc__.splitlines()[0])
    parser.add_argument("--algo", required=True, metavar="ALGO",
                        help="a stable-baselines3 or sb3-contrib algorithm: ppo, sac, td3, a2c, "
                             "ddpg, tqc, trpo, ars, crossq")
    parser.add_argument("--config", metavar="FILE",
                        help="rl-zoo3-format YAML (default agents/hyperparams/ALGO.yml)")
    parser.add_argument("--timesteps", type=int, metavar="N", help="overrides n_timesteps")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--env-kwargs", nargs="*", default=[], metavar="KEY:VALUE",
                        help="environment arguments on top of the YAML's env_kwargs")
    parser.add_argument("--n-envs", type=int, metavar="N", help="overrides n_envs")
    parser.add_argument("--out", metavar="DIR", help="final model folder (default "
                        "LOG_DIR/ALGO_seedS/final)")
    parser.add_argument("--log-dir", default="runs", metavar="DIR",
                        help="TensorBoard logs, checkpoints, evaluations (default runs)")
    parser.add_argument("--eval-freq", type=int, metavar="STEPS")
    parser.add_argument("--eval-episodes", type=int, default=100, metavar="N")
    parser.add_argument("--checkpoint-freq", type=int, metavar="STEPS")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    parser.add_argument("--no-tensorboard", action="store_true")
    parser.add_argument("--residual", metavar="POLICY",
                        help="train a bounded correction on top of this law (a registered "
                             "heuristic, e.g. constant-force, or module:attr) instead of a "
                             "policy of its own")
    parser.add_argument("--residual-scale", type=float, nargs="+", metavar="S",
                        help="the correction's bound: one number or one per action component "
                             "(damping, ratchet; default 1.0 0.0 with --residual, per leg "
                             "group on the planar lander)")
    parser.add_argument("--observe-base", action="store_true",
                        help="with --residual: the agent also sees the law's action")
    parser.add_argument("--residual-mode", choices=("action", "parameter"), default=None,
                        help="with --residual: the correction is added to the law's action "
                             "(default) or corrects the law's parameters (constant-force: the "
                             "mass it assumes)")
    parser.add_argument("--env-id", default=ENV_ID, choices=tuple(ENVIRONMENTS),
                        help=f"the environment (default {ENV_ID}; the YAML's entry of this id)")
    parser.add_argument("-v", "--verbose", type=int, default=1)
    args = parser.parse_args(argv)
    try:
        env_kwargs = parse_env_kwargs(args.env_kwargs)
        algorithm_class(args.algo)
    except ValueError as exc:
        parser.error(str(exc))
    residual = None
    if args.residual is not None:
        try:
            mode = args.residual_mode or "action"
            default = ([1.0, 0.0] * (2 if args.env_id == PLANAR_ENV_ID else 1)
                       if mode == "action" else [0.75])
            residual = residual_spec(args.residual, args.residual_scale or default,
                                     args.observe_base, mode=mode)
        except ValueError as exc:
            parser.error(str(exc))
    elif args.residual_scale is not None or args.observe_base or args.residual_mode:
        parser.error("--residual-scale, --residual-mode and --observe-base need --residual")
    shown = list(sys.argv[1:] if argv is None else argv)
    command = "python -m agents.train " + " ".join(shlex.quote(a) for a in shown)
    config = TrainConfig(args.algo, hyperparams_file=args.config, timesteps=args.timesteps,
                         seed=args.seed, env_kwargs=env_kwargs, n_envs=args.n_envs,
                         out=args.out, log_dir=args.log_dir, eval_freq=args.eval_freq,
                         eval_episodes=args.eval_episodes, checkpoint_freq=args.checkpoint_freq,
                         progress_bar=not args.no_progress, tensorboard=not args.no_tensorboard,
                         verbose=args.verbose, command=command, residual=residual,
                         env_id=args.env_id)
    try:
        result = train(config)
    except ValueError as exc:
        parser.error(str(exc))
    print(f"saved {result.out / 'model.zip'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
