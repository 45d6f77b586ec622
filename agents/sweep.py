"""Sweeps of training runs on Ray Tune: ``vrd-gym sweep CONFIG.yml`` (``python -m agents.sweep``).

    vrd-gym sweep agents/sweeps/shipped.yml                    # a local Ray, the machine's cores
    vrd-gym sweep agents/sweeps/shipped.yml --address auto     # the Ray cluster this node is in
    vrd-gym sweep agents/sweeps/shipped.yml --resume           # go on after a stop or a failure
    vrd-gym sweep agents/sweeps/shipped.yml --timesteps 2048 --list   # the trials, nothing run

A sweep file names grids of trials over algorithms (any stable-baselines3 or sb3-contrib
algorithm), seeds, environments (named sets of environment arguments: domains, springs, ...),
training budgets and hyperparameters (rl-zoo3's format: a hyperparameter file, by default
``agents/hyperparams/ALGO.yml``, with overrides, fixed, grid-searched or drawn), the periodic
evaluation and the benchmark groups of the final evaluation (``agents/sweeps/shipped.yml`` is
an example, annotated). Each trial is a Ray Tune trial that trains with
:func:`agents.train.train` (the code path of ``python -m agents.train``), reports the
periodic evaluation's metrics (the benchmark's, :data:`vrd_gym.benchmark.METRICS`, on seeded
landings of the training domain) with a checkpoint after each, and, at the end, the final
model's metrics on the benchmark groups (``vrd_gym.benchmark.evaluate``). A stopped or failed
sweep goes on with ``--resume`` (each unfinished or failed trial from its last checkpoint); a
failed trial is reported in the table with its error, never fatal to the others.

The result (``OUT/sweep.json`` and ``OUT/trials.csv``, written atomically; ``--json`` prints
the former): every trial with its final evaluation, its benchmark metrics, its learning curve
and its final model (a checkpoint folder that ``vrd-gym evaluate --policies DIR`` takes); the
best trial per algorithm by the sweep's metric; and, per variant (algorithm, environment,
budget, hyperparameters), the interquartile mean of the metric over its seeds with a
bootstrap 95 % interval (:func:`vrd_gym.benchmark.stats.iqm_interval`).

Ray (``pip install 'ray[tune]'``) is needed to run a sweep, not to list one.
"""

from __future__ import annotations

import argparse
import contextlib
import copy
import csv
import io
import itertools
import json
import math
import os
import shlex
import shutil
import sys
import tempfile
import time
import traceback
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from vrd_gym import ENV_ID
from vrd_gym.benchmark import METRICS, SUITE, evaluate
from vrd_gym.benchmark.stats import iqm_interval
from vrd_gym.envs import EnvConfig
from vrd_gym.jsonsafe import json_safe

from .distil import distil
from .train import TrainConfig, algorithm_class, load_hyperparams, train

__all__ = ["SweepSpec", "expand", "load_sweep", "main", "run_sweep", "summarise_trials"]

#: The repository's root (the agents package's parent): a local Ray's workers import from it.
ROOT = Path(__file__).resolve().parent.parent
HYPERPARAMS_DIR = Path(__file__).resolve().parent / "hyperparams"

#: The keys of a sweep file, of one grid and of its evaluation block.
TOP_KEYS = ("name", "metric", "mode", "envs", "evaluation", "grids", "num_samples",
            "search_seed", "resources", "max_concurrent_trials", "tensorboard")
GRID_KEYS = ("algo", "seed", "env", "timesteps", "hyperparams", "overrides", "n_envs")
EVAL_KEYS = ("episodes", "evaluations", "groups", "group_episodes", "replay_buffer")
#: The forms of an override that is searched: a grid of values, or a distribution to draw.
SEARCH_FORMS = ("grid_search", "choice", "uniform", "loguniform", "randint")
#: The algorithm name of a DAgger trial (:func:`agents.distil.distil`, the student of a law
#: taught by the law told the parameters), its default configuration file and the overrides that
#: are DAgger's settings (the arguments of ``distil``), not rl-zoo3 hyperparameters.
DAGGER = "dagger"
DAGGER_CONFIG = "dagger-mass.yml"
DAGGER_SETTINGS = ("iterations", "decisions", "epochs", "batch_size", "learning_rate",
                   "teacher_delay", "deadband_quantile")
#: Those of them that are no rl-zoo3 hyperparameter (batch_size and learning_rate are both).
DAGGER_ONLY = ("iterations", "decisions", "epochs", "teacher_delay", "deadband_quantile")
#: What a trial reports: ``eval/<metric>`` of each periodic evaluation, and at the end
#: ``benchmark/<group>/<metric>`` (the benchmark's metrics, :data:`METRICS`).
DEFAULT_METRIC = "eval/return_mean"


class SweepError(ValueError):
    """A bad sweep file or option: the message names the key, its value and what is valid."""


# ============================================================================ the file ==
@dataclass
class SweepSpec:
    """A sweep file, checked (see ``agents/sweeps/shipped.yml``)."""

    name: str
    grids: list[dict[str, Any]]
    envs: dict[str, dict[str, Any]] = field(default_factory=lambda: {"default": {}})
    metric: str = DEFAULT_METRIC
    mode: str = "max"
    episodes: int = 100  # landings of a periodic evaluation (the training domain)
    evaluations: int = 20  # periodic evaluations per run
    groups: list[str] = field(default_factory=lambda: ["table5"])
    group_episodes: int = 200  # landings of a randomised benchmark group at the end
    replay_buffer: bool = True  # checkpoints hold an off-policy algorithm's replay buffer
    num_samples: int = 1  # draws per grid point of the drawn overrides
    search_seed: int = 0
    cpus_per_trial: float = 1.0
    max_concurrent_trials: int | None = None
    tensorboard: bool = False
    source: str = ""


def _error(where: str, message: str) -> SweepError:
    return SweepError(f"{where}: {message}")


def _list(value: Any) -> list[Any]:
    return list(value) if isinstance(value, list | tuple) else [value]


def _positive_int(where: str, value: Any) -> int:
    if isinstance(value, float) and value.is_integer():
        value = int(value)
    if not isinstance(value, int) or isinstance(value, bool) or value < 1:
        raise _error(where, f"must be a whole number >= 1; got {value!r}")
    return value


def load_sweep(path: str | Path) -> SweepSpec:
    """Read and check a sweep file (every name, value and range, before anything runs)."""
    path = Path(path)
    if not path.is_file():
        raise SweepError(f"{path}: no such sweep file")
    try:
        data = yaml.safe_load(path.read_text())
    except yaml.YAMLError as exc:
        raise SweepError(f"{path}: not valid YAML ({str(exc).splitlines()[0]})") from None
    return parse_sweep(data, source=str(path))


def parse_sweep(data: Any, source: str = "sweep") -> SweepSpec:
    """A sweep's mapping (as read from its YAML file), checked."""
    if not isinstance(data, Mapping):
        raise SweepError(f"{source}: a sweep file is a mapping of {', '.join(TOP_KEYS)}")
    unknown = sorted(set(data) - set(TOP_KEYS))
    if unknown:
        raise _error(source, f"unknown key(s) {', '.join(unknown)}; valid: {', '.join(TOP_KEYS)}")
    name = str(data.get("name") or Path(source).stem)
    if not name.replace("-", "").replace("_", "").isalnum():
        raise _error(f"{source}: name", f"letters, digits, - and _ only; got {name!r}")
    envs = data.get("envs") or {"default": {}}
    if not isinstance(envs, Mapping) or not all(isinstance(v or {}, Mapping)
                                                for v in envs.values()):
        raise _error(f"{source}: envs", "a mapping of names to environment arguments")
    envs = {str(k): dict(v or {}) for k, v in envs.items()}
    for env_name, kwargs in envs.items():
        try:
            EnvConfig(**kwargs)
        except (TypeError, ValueError) as exc:
            raise _error(f"{source}: envs.{env_name}", str(exc)) from None
    spec = SweepSpec(name=name, grids=[], envs=envs, source=source)
    spec.metric = str(data.get("metric", DEFAULT_METRIC))
    if not (spec.metric.startswith("eval/") or spec.metric.startswith("benchmark/")):
        raise _error(f"{source}: metric", "eval/<metric> or benchmark/<group>/<metric>; got "
                     f"{spec.metric!r}")
    key = spec.metric.rsplit("/", 1)[-1]
    if key not in METRICS and key != "train_return_mean":
        raise _error(f"{source}: metric", f"{key!r} is not one of {', '.join(METRICS)}")
    spec.mode = str(data.get("mode", "max"))
    if spec.mode not in ("max", "min"):
        raise _error(f"{source}: mode", f"max or min; got {spec.mode!r}")
    ev = data.get("evaluation") or {}
    if not isinstance(ev, Mapping) or set(ev) - set(EVAL_KEYS):
        raise _error(f"{source}: evaluation", f"a mapping of {', '.join(EVAL_KEYS)}")
    spec.episodes = _positive_int(f"{source}: evaluation.episodes", ev.get("episodes", 100))
    spec.evaluations = _positive_int(f"{source}: evaluation.evaluations",
                                     ev.get("evaluations", 20))
    spec.group_episodes = _positive_int(f"{source}: evaluation.group_episodes",
                                        ev.get("group_episodes", 200))
    spec.groups = [str(g) for g in _list(ev.get("groups", ["table5"]))]
    for g in spec.groups:
        if g not in SUITE:
            raise _error(f"{source}: evaluation.groups", f"{g!r} is not one of "
                         f"{', '.join(SUITE)}")
    if spec.metric.startswith("benchmark/"):
        parts = spec.metric.split("/")
        if len(parts) != 3 or parts[1] not in spec.groups:
            raise _error(f"{source}: metric", "benchmark/<group>/<metric> with a group of "
                         f"evaluation.groups ({', '.join(spec.groups)}); got {spec.metric!r}")
    spec.replay_buffer = bool(ev.get("replay_buffer", True))
    spec.num_samples = _positive_int(f"{source}: num_samples", data.get("num_samples", 1))
    spec.search_seed = int(data.get("search_seed", 0))
    spec.tensorboard = bool(data.get("tensorboard", False))
    res = data.get("resources") or {}
    if not isinstance(res, Mapping) or set(res) - {"cpus_per_trial"}:
        raise _error(f"{source}: resources", "a mapping with cpus_per_trial")
    spec.cpus_per_trial = float(res.get("cpus_per_trial", 1.0))
    if not spec.cpus_per_trial > 0:
        raise _error(f"{source}: resources.cpus_per_trial", f"must be > 0; got "
                     f"{spec.cpus_per_trial!r}")
    mct = data.get("max_concurrent_trials")
    spec.max_concurrent_trials = None if mct is None else _positive_int(
        f"{source}: max_concurrent_trials", mct)
    grids = data.get("grids")
    if not isinstance(grids, list) or not grids:
        raise _error(f"{source}: grids", "a list of grids (each: algo, seed, env, timesteps, "
                     "hyperparams, overrides)")
    for i, grid in enumerate(grids):
        spec.grids.append(_check_grid(f"{source}: grids[{i}]", grid, spec))
    return spec


def _check_grid(where: str, grid: Any, spec: SweepSpec) -> dict[str, Any]:
    if not isinstance(grid, Mapping):
        raise _error(where, f"a mapping of {', '.join(GRID_KEYS)}")
    unknown = sorted(set(grid) - set(GRID_KEYS))
    if unknown:
        raise _error(where, f"unknown key(s) {', '.join(unknown)}; valid: {', '.join(GRID_KEYS)}")
    if "algo" not in grid:
        raise _error(where, "names no algo")
    out: dict[str, Any] = {"algo": [str(a).lower() for a in _list(grid["algo"])]}
    for algo in out["algo"]:
        try:
            algorithm_class("ppo" if algo == DAGGER else algo)  # DAgger's student is a PPO policy
        except ValueError as exc:
            raise _error(f"{where}.algo", str(exc)) from None
        except ImportError:
            raise _error(f"{where}.algo", "stable-baselines3 is not installed (pip install "
                         "'vrd-gym[train]')") from None
    out["seed"] = [int(s) for s in _list(grid.get("seed", 0))]
    out["env"] = [str(e) for e in _list(grid.get("env", next(iter(spec.envs))))]
    for e in out["env"]:
        if e not in spec.envs:
            raise _error(f"{where}.env", f"{e!r} is not one of envs: {', '.join(spec.envs)}")
    out["timesteps"] = [None if t is None else _positive_int(f"{where}.timesteps", t)
                        for t in _list(grid.get("timesteps"))]
    out["n_envs"] = None if grid.get("n_envs") is None else _positive_int(
        f"{where}.n_envs", grid["n_envs"])
    files: dict[str, Path] = {}
    for algo in out["algo"]:
        given = grid.get("hyperparams")
        path = Path(given) if given else HYPERPARAMS_DIR / (
            DAGGER_CONFIG if algo == DAGGER else f"{algo}.yml")
        if given and not path.is_absolute() and not path.is_file():
            path = ROOT / path  # relative to the repository's root
        if not path.is_file():
            raise _error(f"{where}.hyperparams", f"no hyperparameter file for {algo!r} at "
                         f"{given or path.relative_to(ROOT)}")
        try:
            load_hyperparams(path)
        except ValueError as exc:
            raise _error(f"{where}.hyperparams", str(exc)) from None
        files[algo] = path
    out["hyperparams"] = files
    overrides = grid.get("overrides") or {}
    if not isinstance(overrides, Mapping):
        raise _error(f"{where}.overrides", "a mapping of hyperparameters to values")
    for key, value in overrides.items():
        if isinstance(value, Mapping) and len(value) == 1 and next(iter(value)) in SEARCH_FORMS:
            form, arg = next(iter(value.items()))
            if form in ("grid_search", "choice"):
                if not isinstance(arg, list) or not arg:
                    raise _error(f"{where}.overrides.{key}.{form}", "a non-empty list of values")
            elif not (isinstance(arg, list) and len(arg) == 2 and
                      all(isinstance(v, int | float) for v in arg) and arg[0] < arg[1]):
                raise _error(f"{where}.overrides.{key}.{form}", f"[low, high] with low < high; "
                             f"got {arg!r}")
            elif form == "loguniform" and arg[0] <= 0:
                raise _error(f"{where}.overrides.{key}.loguniform", f"low must be > 0; got "
                             f"{arg[0]!r}")
    for key in DAGGER_ONLY:
        if key in overrides and out["algo"] != [DAGGER]:
            raise _error(f"{where}.overrides.{key}", "a setting of DAgger: only in a grid whose "
                         "algo is dagger alone")
    out["overrides"] = dict(overrides)
    return out


def _dagger_budget(hp: Mapping[str, Any], settings: dict[str, Any],
                   timesteps: int | None) -> int:
    """A DAgger trial's decisions (iterations x decisions x landers); a budget given in
    decisions sets ``decisions`` per iteration to fit it (at least one)."""
    iterations = int(settings.setdefault("iterations", 10))
    n_envs = int(hp.get("n_envs", 1))
    if timesteps is not None:
        settings["decisions"] = max(1, timesteps // (iterations * n_envs))
    return iterations * int(settings.setdefault("decisions", 256)) * n_envs


# ========================================================================== the trials ==
def expand(spec: SweepSpec, *, timesteps: int | None = None) -> list[dict[str, Any]]:
    """Every trial of the sweep, in order: the product of each grid's algorithms, environments,
    budgets, grid-searched overrides and seeds, ``num_samples`` draws of the drawn overrides
    (seeded by ``search_seed``) each; ``timesteps`` overrides every trial's budget. A trial is a
    plain mapping (its id, its variant, the rl-zoo3 entry it trains with)."""
    rng = np.random.default_rng(spec.search_seed)
    trials: list[dict[str, Any]] = []
    for gi, grid in enumerate(spec.grids):
        overrides = grid["overrides"]
        searched = {k: v["grid_search"] for k, v in overrides.items()
                    if isinstance(v, Mapping) and "grid_search" in v}
        drawn = {k: v for k, v in overrides.items()
                 if isinstance(v, Mapping) and len(v) == 1 and next(iter(v)) in SEARCH_FORMS
                 and "grid_search" not in v}
        fixed = {k: v for k, v in overrides.items() if k not in searched and k not in drawn}
        combos = [dict(zip(searched, values, strict=True))
                  for values in itertools.product(*searched.values())] or [{}]
        for algo, env, budget in itertools.product(grid["algo"], grid["env"], grid["timesteps"]):
            base = load_hyperparams(grid["hyperparams"][algo])
            for combo in combos:
                for _ in range(spec.num_samples if drawn else 1):
                    draws = {k: _draw(rng, v) for k, v in drawn.items()}
                    chosen = {**fixed, **combo, **draws}
                    own = DAGGER_SETTINGS if algo == DAGGER else ()
                    settings = {k: v for k, v in chosen.items() if k in own}
                    hp = {**copy.deepcopy(base),
                          **{k: v for k, v in chosen.items() if k not in own}}
                    if algo == DAGGER:
                        if grid["n_envs"] is not None:  # distil reads it from the file
                            hp["n_envs"] = grid["n_envs"]
                        steps = _dagger_budget(hp, settings, timesteps or budget)
                    else:
                        steps = timesteps or budget or int(float(hp["n_timesteps"]))
                    variant = json.dumps({"grid": gi, "algo": algo, "env": env,
                                          "timesteps": steps, "overrides": chosen},
                                         sort_keys=True, default=str)
                    for seed in grid["seed"]:
                        trials.append({
                            "id": f"{len(trials):03d}-{algo}-{env}-seed{seed}",
                            "algo": algo, "env": env, "seed": seed, "timesteps": steps,
                            "env_kwargs": dict(spec.envs[env]), "hyperparams": hp,
                            "hyperparams_file": grid["hyperparams"][algo].name,
                            "overrides": chosen, "n_envs": grid["n_envs"], "variant": variant,
                            "dagger": dict(settings) if algo == DAGGER else None,
                        })
    return trials


def _draw(rng: np.random.Generator, value: Mapping[str, Any]) -> Any:
    form, arg = next(iter(value.items()))
    if form == "choice":
        return arg[int(rng.integers(len(arg)))]
    if form == "uniform":
        return float(rng.uniform(arg[0], arg[1]))
    if form == "loguniform":
        return float(math.exp(rng.uniform(math.log(arg[0]), math.log(arg[1]))))
    return int(rng.integers(int(arg[0]), int(arg[1])))  # randint: [low, high)


# ======================================================================= one trial ==
def _trainable(config: dict[str, Any]) -> None:
    """A Tune trial: :func:`agents.train.train` with a report and a checkpoint after every
    periodic evaluation, then the benchmark groups; resumed from its last checkpoint."""
    # Ray Tune is an optional dependency (the ray extra): a trial runs inside it
    from ray import tune  # noqa: PLC0415

    trial, options = config["trial"], config["options"]
    trial_dir = Path(tune.get_context().get_trial_dir())
    resume = None
    checkpoint = tune.get_checkpoint()
    if checkpoint is not None:
        resume = trial_dir / "resume"
        shutil.rmtree(resume, ignore_errors=True)
        checkpoint.to_directory(str(resume))
        if (resume / "benchmark.json").is_file():  # the final model: nothing left to do
            info = json.loads((resume / "run.json").read_text())
            bench = json.loads((resume / "benchmark.json").read_text())
            final = {**_eval_metrics(info["final_eval"]), **_floats(bench), "done": True}
            tune.report(final, checkpoint=tune.Checkpoint.from_directory(str(resume)))
            return
    if trial["algo"] == DAGGER:
        _dagger_trial(trial, options, trial_dir)
        return
    evaluations = int(options["evaluations"])
    cfg = TrainConfig(trial["algo"], hyperparams=trial["hyperparams"],
                      timesteps=trial["timesteps"], seed=trial["seed"],
                      env_kwargs=trial["env_kwargs"], n_envs=trial["n_envs"],
                      out=trial_dir / "final", log_dir=trial_dir / "runs",
                      eval_freq=max(trial["timesteps"] // evaluations, 1),
                      eval_episodes=int(options["episodes"]),
                      checkpoint_replay_buffer=bool(options["replay_buffer"]),
                      progress_bar=False, tensorboard=bool(options["tensorboard"]),
                      command=f"vrd-gym sweep (trial {trial['id']})")

    def on_evaluation(row: dict[str, float], save: Any) -> None:
        with tempfile.TemporaryDirectory(dir=trial_dir) as folder:
            save(Path(folder))
            tune.report(_eval_metrics(row), checkpoint=tune.Checkpoint.from_directory(folder))

    result = train(cfg, on_evaluation=on_evaluation, resume=resume)
    bench = _benchmark(result.policy, result.out, options)
    final = {**_eval_metrics(result.evaluations[-1]), **bench, "done": True}
    tune.report(final, checkpoint=tune.Checkpoint.from_directory(str(result.out)))


def _benchmark(policy: Any, out: Path, options: Mapping[str, Any]) -> dict[str, float]:
    """The benchmark groups' metrics of the final model (``policy``, saved in ``out``; the
    metrics are written beside it)."""
    groups = [SUITE[g] for g in options["groups"]]
    ev = evaluate([policy], groups, episodes=int(options["group_episodes"]))
    bench = {f"benchmark/{r.scenario}/{k}": v for r in ev.results for k, v in r.metrics.items()}
    (out / "benchmark.json").write_text(json.dumps(json_safe(bench), indent=1))
    return bench


def _dagger_trial(trial: Mapping[str, Any], options: Mapping[str, Any],
                  trial_dir: Path) -> None:
    """A DAgger trial: :func:`agents.distil.distil` from the trial's configuration (written
    to the trial's folder), every iteration's evaluation reported after the run (DAgger keeps
    no checkpoint between iterations: an interrupted trial starts again, a minute's work),
    then the benchmark groups."""
    from ray import tune  # noqa: PLC0415 - inside a Ray Tune trial

    config = trial_dir / "config.yml"
    config.write_text(yaml.safe_dump({ENV_ID: trial["hyperparams"]}, sort_keys=False))
    out = distil(config=config, seed=int(trial["seed"]), env_kwargs=trial["env_kwargs"],
                 out=trial_dir / "final", eval_episodes=int(options["episodes"]), verbose=0,
                 command=f"vrd-gym sweep (trial {trial['id']})", **trial["dagger"])
    with open(out / "evaluations.csv", newline="") as fh:
        rows = [{k: float(v) for k, v in r.items()} for r in csv.DictReader(fh)]
    for row in rows[:-1]:
        tune.report(_eval_metrics(row))
    from vrd_gym.policies import load_agent  # noqa: PLC0415 - needs stable-baselines3

    final = {**_eval_metrics(rows[-1]), **_benchmark(load_agent(out), out, options),
             "done": True}
    tune.report(final, checkpoint=tune.Checkpoint.from_directory(str(out)))


def _eval_metrics(row: Mapping[str, float]) -> dict[str, float]:
    out = {"timesteps": int(row["timesteps"]), "train_time_s": float(row["time_s"])}
    out.update({f"eval/{k}": v for k, v in _floats(row).items()
                if k not in ("timesteps", "time_s")})
    return out


def _floats(d: Mapping[str, Any]) -> dict[str, float]:
    """Numbers as floats, a JSON null as NaN."""
    return {k: math.nan if v is None else float(v) for k, v in d.items()}


def _trial_name(trial: Any) -> str:
    return str(trial.config["trial"]["id"])


# ========================================================================= the sweep ==
@dataclass
class SweepResult:
    """The sweep's table: every trial (:func:`summarise_trials`), the best per algorithm, the
    IQM over seeds of each variant, and where it was written."""

    spec: SweepSpec
    trials: list[dict[str, Any]]
    best: dict[str, dict[str, Any]]
    iqm: list[dict[str, Any]]
    out: Path
    wall_time_s: float

    def to_json(self) -> dict[str, Any]:
        return json_safe({"name": self.spec.name, "source": self.spec.source,
                          "metric": self.spec.metric, "mode": self.spec.mode,
                          "groups": self.spec.groups, "trials": self.trials,
                          "best": self.best, "iqm": self.iqm, "out": str(self.out),
                          "wall_time_s": round(self.wall_time_s, 1)})


def run_sweep(spec: SweepSpec, out: str | Path, *, address: str | None = None,
              num_cpus: int | None = None, resume: bool = False, timesteps: int | None = None,
              storage: str | None = None, verbose: int = 1) -> SweepResult:
    """Run (or, with ``resume``, go on with) the sweep on Ray Tune; write ``OUT/sweep.json``
    and ``OUT/trials.csv``. ``address``: a running cluster (None: this process's Ray, else a
    local one of ``num_cpus`` CPUs). ``storage``: where Tune keeps the experiment and the
    checkpoints (its ``storage_path``: default ``OUT/tune``; on a cluster of several nodes a
    folder every node sees, or a ``s3://``-style URI)."""
    # Ray Tune is an optional dependency (the ray extra): imported when a sweep runs
    from ray import tune  # noqa: PLC0415

    from vrd_gym.benchmark.backend import init_ray  # noqa: PLC0415 - next to its import of ray

    # a checkpoint per evaluation is the design: Tune's warning about frequent snapshots is noise
    os.environ.setdefault("TUNE_WARN_EXCESSIVE_EXPERIMENT_CHECKPOINT_SYNC_THRESHOLD_S", "0")
    t0 = time.perf_counter()
    out = Path(out).resolve()
    storage = storage or str(out / "tune")
    if "://" not in storage:
        storage = str(Path(storage).resolve())
    exp_dir = f"{storage.rstrip('/')}/{spec.name}"
    trials = expand(spec, timesteps=timesteps)
    options = {"episodes": spec.episodes, "evaluations": spec.evaluations,
               "groups": spec.groups, "group_episodes": spec.group_episodes,
               "replay_buffer": spec.replay_buffer, "tensorboard": spec.tensorboard}
    exists = tune.Tuner.can_restore(exp_dir)
    if resume and not exists:
        raise SweepError(f"--resume: no sweep {spec.name!r} to go on with in {storage}")
    if exists and not resume:
        raise SweepError(f"--out: {storage} already holds the sweep {spec.name!r}; --resume "
                         "to go on with it, or another --out")
    started = init_ray(address, num_cpus=num_cpus, python_path=[str(ROOT)])
    try:
        trainable = tune.with_resources(_trainable, {"cpu": spec.cpus_per_trial})
        if resume:
            tuner = tune.Tuner.restore(exp_dir, trainable, resume_unfinished=True,
                                       resume_errored=True)
        else:
            out.mkdir(parents=True, exist_ok=True)
            tuner = tune.Tuner(
                trainable,
                param_space={"trial": tune.grid_search(trials), "options": options},
                tune_config=tune.TuneConfig(
                    max_concurrent_trials=spec.max_concurrent_trials,
                    trial_name_creator=_trial_name, trial_dirname_creator=_trial_name),
                run_config=tune.RunConfig(
                    name=spec.name, storage_path=storage, verbose=verbose,
                    # a failed trial is reported, never fatal to the others; --resume retries
                    failure_config=tune.FailureConfig(max_failures=0, fail_fast=False),
                    checkpoint_config=tune.CheckpointConfig(num_to_keep=2)))
        grid = tuner.fit()
    finally:
        if started is not None:
            started.shutdown()
    rows = summarise_trials(grid, spec)
    result = SweepResult(spec, rows, best_trials(rows, spec), iqm_table(rows, spec), out,
                         time.perf_counter() - t0)
    _write_atomic(out / "sweep.json", json.dumps(result.to_json(), indent=1,
                                                 allow_nan=False) + "\n")
    _write_atomic(out / "trials.csv", _trials_csv(rows, spec))
    return result


def summarise_trials(grid: Any, spec: SweepSpec) -> list[dict[str, Any]]:
    """One row per trial of a Tune ``ResultGrid``: its settings, status (``done``,
    ``error``, ``unfinished``), error, last periodic evaluation, benchmark metrics, learning
    curve (``timesteps`` and the metric of every periodic evaluation) and final model."""
    rows = []
    for res in grid:
        trial = res.config["trial"]
        metrics = dict(res.metrics or {})
        status = "done" if metrics.get("done") else ("error" if res.error else "unfinished")
        curve: list[dict[str, float]] = []
        frame = res.metrics_dataframe
        key = spec.metric if spec.metric.startswith("eval/") else DEFAULT_METRIC
        if frame is not None and key in frame:
            seen = set()
            for t, v in zip(frame["timesteps"], frame[key], strict=True):
                if int(t) not in seen:  # the final report repeats the last evaluation
                    seen.add(int(t))
                    curve.append({"timesteps": int(t), key: float(v)})
        error = None
        if res.error is not None:  # the trial's own exception, in one line
            cause = getattr(res.error, "cause", None) or res.error
            text = str(cause).strip().splitlines()
            error = f"{type(cause).__name__}: {text[0] if text else ''}"[:300]
        model = res.checkpoint.path if res.checkpoint is not None and status == "done" else None
        rows.append({
            "id": trial["id"], "algo": trial["algo"], "env": trial["env"],
            "seed": trial["seed"], "timesteps": trial["timesteps"],
            "overrides": trial["overrides"], "variant": trial["variant"], "status": status,
            "error": error, "metric": metrics.get(spec.metric, math.nan),
            "timesteps_done": metrics.get("timesteps"),
            "train_time_s": metrics.get("train_time_s"),
            "eval": {k[5:]: v for k, v in metrics.items() if k.startswith("eval/")},
            "benchmark": {g: {k.split("/", 2)[2]: v for k, v in metrics.items()
                              if k.startswith(f"benchmark/{g}/")} for g in spec.groups},
            "learning_curve": curve, "model": model,
        })
    return sorted(rows, key=lambda r: r["id"])


def _better(spec: SweepSpec, a: float, b: float) -> bool:
    return a > b if spec.mode == "max" else a < b


def best_trials(rows: Sequence[dict[str, Any]], spec: SweepSpec) -> dict[str, dict[str, Any]]:
    """The best finished trial of each algorithm on each environment (``"ALGO/ENV"``) by the
    sweep's metric (an agent is chosen for the task it is trained on)."""
    best: dict[str, dict[str, Any]] = {}
    for r in rows:
        value = r["metric"]
        if r["status"] != "done" or value is None or not math.isfinite(value):
            continue
        key = f"{r['algo']}/{r['env']}"
        held = best.get(key)
        if held is None or _better(spec, value, held["metric"]):
            best[key] = {"id": r["id"], "algo": r["algo"], "env": r["env"], "metric": value,
                         "seed": r["seed"], "model": r["model"]}
    return best


def iqm_table(rows: Sequence[dict[str, Any]], spec: SweepSpec) -> list[dict[str, Any]]:
    """Per variant (algorithm, environment, budget, overrides): the IQM of the metric over its
    finished seeds, with a bootstrap 95 % interval (NaN below two seeds)."""
    by: dict[str, list[dict[str, Any]]] = {}
    for r in rows:
        by.setdefault(r["variant"], []).append(r)
    table = []
    for variant, members in by.items():
        done = [r for r in members if r["status"] == "done" and r["metric"] is not None
                and math.isfinite(r["metric"])]
        value, lo, hi = iqm_interval([r["metric"] for r in done]) if done else (math.nan,) * 3
        first = members[0]
        table.append({"algo": first["algo"], "env": first["env"],
                      "timesteps": first["timesteps"], "overrides": first["overrides"],
                      "seeds": [r["seed"] for r in done], "failed": len(members) - len(done),
                      "iqm": value, "ci_low": lo, "ci_high": hi, "variant": variant})
    return table


def _trials_csv(rows: Sequence[dict[str, Any]], spec: SweepSpec) -> str:
    buf = io.StringIO()
    keys = ["id", "algo", "env", "seed", "timesteps", "status", "metric", "train_time_s"]
    bench = [f"{g}/return_mean" for g in spec.groups]
    w = csv.writer(buf)
    w.writerow([*keys[:-2], spec.metric, *bench, "train_time_s", "overrides", "error", "model"])
    for r in rows:
        w.writerow([r["id"], r["algo"], r["env"], r["seed"], r["timesteps"], r["status"],
                    r["metric"], *[r["benchmark"][g].get("return_mean") for g in spec.groups],
                    r["train_time_s"], json.dumps(r["overrides"], default=str), r["error"] or "",
                    r["model"] or ""])
    return buf.getvalue()


def _write_atomic(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` so that a reader never sees half a file."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.")
    with os.fdopen(fd, "w") as fh:
        fh.write(text)
    os.replace(tmp, path)


def format_table(result: SweepResult) -> str:
    """The sweep's table: every trial, the best per algorithm, the IQM over seeds."""
    spec = result.spec

    def num(x: Any, digits: int = 3) -> str:
        return "n/a" if x is None or not math.isfinite(float(x)) else f"{float(x):.{digits}f}"

    head = ["trial", "status", "decisions", spec.metric,
            *[f"{g} return" for g in spec.groups], "train time"]
    lines = [" | ".join(head), " | ".join("---" for _ in head)]
    for r in result.trials:
        cells = [r["id"], r["status"] if not r["error"] else f"error ({r['error']})",
                 str(r["timesteps_done"] or 0), num(r["metric"]),
                 *[num(r["benchmark"][g].get("return_mean")) for g in spec.groups],
                 f"{num(r['train_time_s'], 0)} s"]
        lines.append(" | ".join(cells))
    lines += ["", f"best trial per algorithm and environment ({spec.mode} of {spec.metric}):"]
    for key, b in result.best.items():
        lines.append(f"  {key}: {b['id']} ({num(b['metric'])}), model {b['model']}")
    if not result.best:
        lines.append("  none finished")
    lines += ["", f"IQM of {spec.metric} over seeds, with its bootstrap 95 % interval:"]
    for v in result.iqm:
        extra = f", overrides {v['overrides']}" if v["overrides"] else ""
        failed = f", {v['failed']} failed" if v["failed"] else ""
        lines.append(f"  {v['algo']} on {v['env']}, {v['timesteps']} decisions{extra}: "
                     f"{num(v['iqm'])} [{num(v['ci_low'])}, {num(v['ci_high'])}] over "
                     f"{len(v['seeds'])} seed(s){failed}")
    lines.append(f"\nwrote {result.out / 'sweep.json'} and trials.csv in "
                 f"{result.wall_time_s:.0f} s")
    return "\n".join(lines)


# ====================================================================== command line ==
class _Parser(argparse.ArgumentParser):
    """argparse that reports a bad value in one line and exits with status 2."""

    def error(self, message: str) -> None:  # type: ignore[override]
        self.exit(2, f"{self.prog}: error: {message}\n")


def _parser(prog: str) -> argparse.ArgumentParser:
    p = _Parser(prog=prog, description=__doc__.splitlines()[0])
    p.add_argument("config", metavar="CONFIG.yml", help="the sweep file")
    p.add_argument("--address", metavar="ADDR",
                   help="a running Ray cluster (auto, HOST:6379, ray://HOST:10001); default: "
                        "a local Ray with the machine's cores")
    p.add_argument("--num-cpus", type=int, metavar="N",
                   help="CPUs of a local Ray (default: the machine's)")
    p.add_argument("--out", metavar="DIR",
                   help="results folder (default runs/sweeps/NAME): sweep.json, trials.csv, "
                        "the Tune experiment")
    p.add_argument("--storage", metavar="PATH|URI",
                   help="where Tune keeps the experiment and checkpoints (default OUT/tune; on "
                        "a cluster of several nodes a folder every node sees, or s3://...)")
    p.add_argument("--resume", action="store_true",
                   help="go on with the sweep in --out (unfinished and failed trials from "
                        "their last checkpoint)")
    p.add_argument("--timesteps", type=int, metavar="N",
                   help="every trial's budget (decisions), instead of the file's")
    p.add_argument("--eval-episodes", type=int, metavar="N",
                   help="landings of a periodic evaluation, instead of the file's")
    p.add_argument("--evaluations", type=int, metavar="N",
                   help="periodic evaluations per trial, instead of the file's")
    p.add_argument("--group-episodes", type=int, metavar="N",
                   help="landings of a randomised benchmark group, instead of the file's")
    p.add_argument("--list", action="store_true", help="print the trials and stop")
    p.add_argument("--json", action="store_true", help="print the result as one JSON object")
    return p


def main(argv: Sequence[str] | None = None, prog: str = "vrd-gym sweep") -> int:
    """``vrd-gym sweep``: check everything, run the sweep, print its table (or JSON)."""
    args = _parser(prog).parse_args(argv)
    try:
        spec = load_sweep(args.config)
        for name in ("timesteps", "eval_episodes", "evaluations", "group_episodes",
                     "num_cpus"):
            value = getattr(args, name)
            if value is not None and value < 1:
                raise SweepError(f"--{name.replace('_', '-')}: must be at least 1; got {value}")
        if args.eval_episodes is not None:
            spec.episodes = args.eval_episodes
        if args.evaluations is not None:
            spec.evaluations = args.evaluations
        if args.group_episodes is not None:
            spec.group_episodes = args.group_episodes
        if args.list:
            for t in expand(spec, timesteps=args.timesteps):
                extra = f" {json.dumps(t['overrides'], default=str)}" if t["overrides"] else ""
                print(f"{t['id']}: {t['algo']} on {t['env']} {t['env_kwargs']}, seed "
                      f"{t['seed']}, {t['timesteps']} decisions{extra}")
            return 0
        if args.num_cpus is not None and args.address is not None:
            raise SweepError("--num-cpus: a local Ray's; not with --address")
        try:
            import ray.tune  # noqa: F401, PLC0415 - the optional dependency, checked first
        except ImportError:
            raise SweepError("a sweep runs on Ray Tune: pip install 'vrd-gym[ray]'") from None
        out = Path(args.out) if args.out else Path("runs") / "sweeps" / spec.name
        with _quiet_stdout(args.json):
            result = run_sweep(spec, out, address=args.address, num_cpus=args.num_cpus,
                               resume=args.resume, timesteps=args.timesteps,
                               storage=args.storage, verbose=0 if args.json else 1)
    except SweepError as exc:
        print(f"{prog}: error: {exc}", file=sys.stderr)
        return 2
    if args.json:
        print(json.dumps(result.to_json(), allow_nan=False))
    else:
        print(format_table(result))
    failed = sum(r["status"] != "done" for r in result.trials)
    if failed:
        print(f"{failed} of {len(result.trials)} trials did not finish (see the table); "
              f"{shlex.join([*prog.split(), *_given(args), '--resume'])} "
              "goes on with them", file=sys.stderr)
    return 0


def _given(args: argparse.Namespace) -> list[str]:
    """The options that name the sweep's place (for the --resume hint)."""
    words = [args.config]
    for name in ("out", "storage", "address"):
        if getattr(args, name):
            words += [f"--{name}", str(getattr(args, name))]
    return words


@contextlib.contextmanager
def _quiet_stdout(quiet: bool) -> Iterator[None]:
    """With ``--json`` nothing but the JSON object reaches stdout (Tune's messages go to
    stderr)."""
    if not quiet:
        yield
        return
    with contextlib.redirect_stdout(sys.stderr):
        yield


if __name__ == "__main__":
    try:
        raise SystemExit(main(prog="python -m agents.sweep"))
    except KeyboardInterrupt:
        traceback.print_exc(limit=0)
        raise SystemExit(130) from None
