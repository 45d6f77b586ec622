"""Distil a privileged teacher into a residual student by DAgger (Ross et al. 2011).

    python -m agents.distil --seed 0            # the shipped dagger-mass (pretrained/MANIFEST.md)
    python -m agents.distil --config agents/hyperparams/ppo-residual.yml --out runs/dagger/final

The teacher is the ``constant-force`` law told each landing's chassis mass (a privileged
controller, :class:`KnownMassTeacher`: the one parameter the law assumes and the episode
draws); the student is the correction of a residual agent on the plain law (the mass not
observed), the actor of a stable-baselines3 PPO model in the configuration's architecture,
frame skip and frame stack. DAgger: the first iteration's landings are flown by the teacher,
the later ones by the student; at every decision the teacher's action on the student's state
is the label (the correction that turns the law's action into the teacher's,
``(a_teacher - a_law) / scale``; for a correction of the law's mass, ``log(m / m_law) / scale``),
every labelled decision is kept (for a mass correction: those before the law latches its
ratchet, after which the law's action does not depend on the mass), and the student is fitted
to all of them by least squares after each iteration. The observation statistics
(``VecNormalize``) are gathered during the first iteration and then frozen, so that every kept
observation is normalised alike.

A correction of the law's mass is then given a deadband (:mod:`vrd_gym.policies.residual`):
the student is flown on ``eval_episodes`` landings of the training domain with the chassis mass
fixed at the law's own (seeds from ``agents.train.EVAL_SEED``; there the correct correction is
none), and the ``deadband_quantile`` quantile (default 0.99) of the magnitude of its corrections
before the ratchet latches becomes the deadband: a correction no larger than the student's own
error where none is due is dropped, so the law is kept where the student cannot tell the mass
from the law's. The rule is fixed before any benchmark landing is flown, on training landings.

The result is saved as ``agents.train`` saves a run (``model.zip`` of PPO, ``vecnormalize.pkl``,
``run.json`` with the residual, ``evaluations.csv``, ``learning_curve.png``; the periodic
evaluation on the same 100 seeded landings as ``agents.train``'s), so ``vrd-gym evaluate
--policies DIR`` evaluates it and ``python -m agents.train --init-model DIR`` fine-tunes it with
PPO. The ``imitation`` library (DAgger and behaviour cloning for stable-baselines3) pins
Gymnasium 0.29 and stable-baselines3 2.2, older than this project's, so the loop is written here.
"""

from __future__ import annotations

import argparse
import json
import shlex
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from agents.train import (
    EVAL_SEED,
    HYPERPARAMS_DIR,
    _cpu_time_s,
    _versions,
    _with_residual,
    action_repeat_wrapper,
    load_hyperparams,
    parse_env_kwargs,
    plot_learning_curve,
    prepare,
    reference_scores,
    residual_spec,
)
from vrd_gym import ENV_ID
from vrd_gym.benchmark import episode_records, summarise
from vrd_gym.envs import EnvConfig
from vrd_gym.envs.domain import TABLE5_RANGES
from vrd_gym.policies import AgentPolicy, ConstantForce, rollout
from vrd_gym.policies.residual import DEFAULT_BASE, residual_vec_env
from vrd_gym.sb3 import make_vec_env

DEFAULT_CONFIG = HYPERPARAMS_DIR / "dagger-mass.yml"


class KnownMassTeacher(ConstantForce):
    """``constant-force`` with each landing's own chassis mass: a privileged controller (it is
    told a parameter the lander does not measure), the teacher of :func:`distil`.

    As a policy of the benchmark it plans with the episodes' parameters
    (``needs_episode_parameters``); in training, :meth:`set_masses` gives rows their new
    episodes' masses.
    """

    name = "constant-force-known-mass"
    kind = "oracle"
    description = "constant-force told each landing's chassis mass (privileged)"
    needs_episode_parameters = True

    def __init__(self, *args: Any, known_from_step: int = 0, **kwargs: Any):
        if known_from_step < 0:
            raise ValueError(f"known_from_step = {known_from_step!r} must be >= 0")
        self.known_from_step = int(known_from_step)
        super().__init__(*args, **kwargs)

    def reset(self, n: int = 1) -> None:
        super().reset(n)
        self.masses = np.full(self.n, self.params.lander_mass_kg)

    @property
    def assumed_masses(self) -> np.ndarray:
        """The mass each row's law uses now: the design's before ``known_from_step`` control
        steps of its episode (nothing measured yet), the landing's own from then on."""
        return np.where(self.steps >= self.known_from_step, self.masses,
                        self.params.lander_mass_kg)

    def plan(self, params: Sequence[Any], config: EnvConfig) -> None:
        self.set_masses(np.arange(len(params)), params)

    def set_masses(self, rows: np.ndarray, params: Sequence[Any]) -> None:
        """Rows ``rows`` land with the chassis masses of ``params`` (one each)."""
        self.masses[rows] = [p.lander_mass_kg for p in params]

    def damping(self, m: dict[str, np.ndarray]) -> np.ndarray:
        self.mass_kg = self.assumed_masses  # the law's mass, row by row
        return super().damping(m)


def _labels_wrapper(venv: Any, teacher: KnownMassTeacher) -> Any:
    """``venv`` with the teacher's action on every observation kept in ``.action`` (the
    teacher follows each sub-environment's episodes, told their masses)."""
    from stable_baselines3.common.vec_env import VecEnvWrapper  # noqa: PLC0415

    class TeacherLabels(VecEnvWrapper):
        def reset(self) -> np.ndarray:
            obs = self.venv.reset()
            teacher.reset(self.num_envs)
            teacher.set_masses(np.arange(self.num_envs), self.venv.get_attr("params"))
            self.action = teacher.act(obs)
            return obs

        def step_wait(self) -> Any:
            obs, rew, dones, infos = self.venv.step_wait()
            if dones.any():
                ended = np.flatnonzero(dones)
                teacher.reset_rows(ended)
                params = self.venv.get_attr("params")
                teacher.set_masses(ended, [params[i] for i in ended])
            self.action = teacher.act(obs)
            return obs, rew, dones, infos

    return TeacherLabels(venv)


def calibrate_deadband(agent: AgentPolicy, residual: dict[str, Any],
                       env_kwargs: dict[str, Any], n_episodes: int,
                       quantile: float) -> tuple[float, dict[str, float]]:
    """The deadband of a mass correction (see the module docstring): the ``quantile`` of the
    magnitude of the student's corrections before the law latches its ratchet, on
    ``n_episodes`` landings of the training domain (``env_kwargs``) with the chassis mass fixed
    at the law's (seeds from :data:`EVAL_SEED`). Returns it and the spread it came from."""
    if not 0.0 <= quantile <= 1.0:
        raise ValueError(f"deadband_quantile = {quantile!r} must be in [0, 1]")
    policy = _with_residual(agent, {**residual, "deadband": 0.0})
    base = policy.base
    domain = env_kwargs.get("domain", "table5")
    ranges = dict(TABLE5_RANGES) if domain == "table5" else dict(domain)
    ranges["lander_mass_kg"] = float(base.mass_kg)
    config = EnvConfig(**{**env_kwargs, "domain": ranges})
    seen: list[np.ndarray] = []
    correct = base.correct

    def record(x: np.ndarray) -> None:
        x = np.asarray(x, dtype=np.float64).reshape(base.n, -1)
        seen.append(np.abs(x[~base.latched, 0]))
        correct(x)

    base.correct = record
    try:
        rollout(policy, config, n_episodes=n_episodes, seed=EVAL_SEED)
    finally:
        del base.correct  # the method of the class again
    mags = np.concatenate(seen) if seen else np.zeros(1)
    band = float(np.quantile(mags, quantile))
    return band, {"quantile": quantile, "deadband": band, "median": float(np.median(mags)),
                  "max": float(mags.max()), "corrections": int(mags.size),
                  "landings": n_episodes, "mass_kg": float(base.mass_kg)}


def distil(
    *,
    config: str | Path = DEFAULT_CONFIG,
    seed: int = 0,
    iterations: int = 10,
    decisions: int = 256,
    epochs: int = 16,
    batch_size: int = 2048,
    learning_rate: float = 1e-3,
    teacher_delay: int | None = None,
    env_kwargs: dict[str, Any] | None = None,
    out: str | Path | None = None,
    eval_episodes: int = 100,
    deadband_quantile: float | None = 0.99,
    verbose: int = 1,
    command: str | None = None,
) -> Path:
    """Run DAgger (see the module docstring); returns the output folder.

    ``iterations`` rounds of ``decisions`` decisions of every lander of the configuration's
    ``n_envs``; after each, ``epochs`` passes over every kept decision in minibatches of
    ``batch_size`` (Adam, ``learning_rate``), then the periodic evaluation. The teacher knows
    the mass from ``teacher_delay`` control steps after touchdown on (default: one decision of
    the student, its frame skip: its first decision has measured nothing and is labelled with
    the law's own mass). ``deadband_quantile``: the calibration of a mass correction's
    deadband (:func:`calibrate_deadband`; None: none), after the last iteration; the last
    periodic evaluation is then the student with its deadband.
    """
    import torch  # noqa: PLC0415 - optional dependency (the train extra)

    torch.set_num_threads(1)
    from stable_baselines3 import PPO  # noqa: PLC0415
    from stable_baselines3.common.vec_env import VecFrameStack, VecNormalize  # noqa: PLC0415

    for name, value in (("iterations", iterations), ("decisions", decisions),
                        ("epochs", epochs), ("batch_size", batch_size)):
        if value < 1:
            raise ValueError(f"{name} = {value!r} must be at least 1")
    t0, cpu0 = time.perf_counter(), _cpu_time_s()
    config = Path(config)
    raw = load_hyperparams(config)
    hp = prepare(raw)
    if hp["residual"] is None:
        raise ValueError(f"{config}: the student is a residual; the configuration needs a "
                         "vrd_gym.policies.residual.ResidualWrapper entry in env_wrapper")
    given = dict(hp["residual"])
    residual = residual_spec(given.pop("base", DEFAULT_BASE), given.pop("scale", 1.0),
                             bool(given.pop("observe_base", False)),
                             given.pop("base_kwargs", None), given.pop("mode", "action"))
    parameter = residual["mode"] == "parameter"
    kwargs = {**hp["env_kwargs"], **(env_kwargs or {})}
    out = Path(out) if out is not None else Path("runs") / f"dagger_seed{seed}" / "final"
    out.mkdir(parents=True, exist_ok=True)
    scale = np.asarray(residual["scale"], dtype=np.float64)
    if scale.size == 1 and not parameter:
        scale = np.full(2, scale[0])
    active = scale > 0  # the components the correction may move

    delay = hp["action_repeat"] if teacher_delay is None else int(teacher_delay)
    # the teacher is the student's law (its leg's spring) told the mass
    spring = residual["kwargs"].get("spring", "vrd")
    if kwargs.get("spring", spring) != spring:
        raise ValueError(f"spring = {kwargs['spring']!r} of the environment is not the law's "
                         f"({spring!r}, {config.name}'s residual base); valid: {spring!r}")
    teacher = KnownMassTeacher(known_from_step=delay, spring=spring)
    labels = _labels_wrapper(make_vec_env(hp["n_envs"], seed=seed, **kwargs), teacher)
    res = residual_vec_env(labels, residual["entry_point"], base_kwargs=residual["kwargs"],
                           scale=residual["scale"], observe_base=residual["observe_base"],
                           mode=residual["mode"])
    venv: Any = action_repeat_wrapper(res, hp["action_repeat"])
    if hp["normalize"] is not None:
        venv = VecNormalize(venv, **hp["normalize"])
    if hp["frame_stack"] > 1:
        venv = VecFrameStack(venv, hp["frame_stack"])
    model = PPO(hp["policy"], venv, seed=seed, device="cpu", **hp["algo_kwargs"])
    policy = model.policy
    params = [*policy.mlp_extractor.policy_net.parameters(), *policy.action_net.parameters()]
    optimiser = torch.optim.Adam(params, lr=learning_rate)
    rng = np.random.default_rng(seed)
    eval_config = EnvConfig(**kwargs)

    def student(obs: np.ndarray) -> np.ndarray:
        with torch.no_grad():
            mean = policy.get_distribution(torch.as_tensor(obs)).distribution.mean
        return np.clip(mean.numpy(), -1.0, 1.0)

    def target() -> np.ndarray:
        """The correction that turns the law's action into the teacher's (in parameter mode:
        the law's mass into the teacher's, the landing's own)."""
        if parameter:
            x = np.log(teacher.assumed_masses / res.base.mass_kg)[:, None]
            return np.clip(x / scale, -1.0, 1.0)
        u = np.zeros_like(res.base_action)
        u[:, active] = (labels.action[:, active] - res.base_action[:, active]) / scale[active]
        return np.clip(u, -1.0, 1.0)

    rows: list[dict[str, float]] = []

    def evaluate(iteration: int, decisions_so_far: int) -> None:
        norm = model.get_vec_normalize_env()
        agent = AgentPolicy(model, norm, action_repeat=hp["action_repeat"],
                            frame_stack=hp["frame_stack"])
        run = rollout(_with_residual(agent, residual), eval_config, n_episodes=eval_episodes,
                      seed=EVAL_SEED)
        m = summarise(episode_records(run.infos, eval_config))
        rows.append({"timesteps": decisions_so_far, "iteration": iteration,
                     "time_s": time.perf_counter() - t0, "cpu_time_s": _cpu_time_s() - cpu0,
                     "train_return_mean": float("nan"), **m})
        if verbose:
            print(f"iteration {iteration} ({decisions_so_far} decisions): return "
                  f"{m['return_mean']:.3f}, peak/best {m['peak_over_best_mean']:.3f}, "
                  f"bottom-out {m['bottom_out_rate']:.2f}", file=sys.stderr)

    xs: list[np.ndarray] = []
    ys: list[np.ndarray] = []
    obs = venv.reset()
    total = 0
    evaluate(0, 0)
    rows[-1].update(bc_mse=float("nan"), label_var=float("nan"))
    for it in range(iterations):
        if it == 1 and isinstance(model.get_vec_normalize_env(), VecNormalize):
            model.get_vec_normalize_env().training = False  # frozen after the first round
        for _ in range(decisions):
            u_star = target()
            # a parameter correction matters only while the law uses the parameter: not once
            # its ratchet is latched (it then holds the leg with the damper open)
            keep = ~res.base.latched if parameter else slice(None)
            xs.append(np.asarray(obs, dtype=np.float32)[keep].copy())
            ys.append(u_star.astype(np.float32)[keep])
            act = u_star if it == 0 else student(obs)
            obs, _, _, _ = venv.step(act)
            total += hp["n_envs"]
        x = torch.as_tensor(np.concatenate(xs))
        y = torch.as_tensor(np.concatenate(ys))
        n = x.shape[0]
        for _ in range(epochs):
            order = torch.as_tensor(rng.permutation(n))
            for start in range(0, n, batch_size):
                idx = order[start: start + batch_size]
                mean = policy.get_distribution(x[idx]).distribution.mean
                loss = ((mean - y[idx]) ** 2).mean()
                optimiser.zero_grad()
                loss.backward()
                optimiser.step()
        with torch.no_grad():  # the fit over every kept decision, against the labels' spread
            fit = float(((policy.get_distribution(x).distribution.mean - y) ** 2).mean())
        evaluate(it + 1, total)
        rows[-1].update(bc_mse=fit, label_var=float(y.var(dim=0).mean()))
        if verbose:
            print(f"  fit: mean squared error {fit:.5f}, labels' variance "
                  f"{rows[-1]['label_var']:.5f}, {n} decisions", file=sys.stderr)
    calibration = None
    if parameter and deadband_quantile is not None:
        agent = AgentPolicy(model, model.get_vec_normalize_env(),
                            action_repeat=hp["action_repeat"], frame_stack=hp["frame_stack"])
        band, calibration = calibrate_deadband(agent, residual, kwargs, eval_episodes,
                                               deadband_quantile)
        residual = {**residual, "deadband": band}
        evaluate(iterations + 1, total)  # the student with its deadband
        rows[-1].update(bc_mse=rows[-2]["bc_mse"], label_var=rows[-2]["label_var"])
        if verbose:
            print(f"deadband {band:.4f} (the {deadband_quantile:g} quantile of "
                  f"{calibration['corrections']} corrections at the law's mass)", file=sys.stderr)
    wall, cpu = time.perf_counter() - t0, _cpu_time_s() - cpu0
    references = reference_scores(kwargs, eval_episodes)

    model.save(out / "model.zip")
    norm = model.get_vec_normalize_env()
    if norm is not None:
        norm.save(str(out / "vecnormalize.pkl"))
    with open(out / "evaluations.csv", "w") as fh:
        keys = list(rows[0])
        fh.write(",".join(keys) + "\n")
        for r in rows:
            fh.write(",".join(repr(float(r[k])) for k in keys) + "\n")
    info = {
        "algo": "ppo",
        "method": "dagger",
        "teacher": {"name": KnownMassTeacher.name, "known_from_step": delay, "spring": spring},
        "env_id": ENV_ID,
        "command": command or f"python -m agents.distil --seed {seed}",
        "seed": seed,
        "timesteps": total,
        "dagger": {"iterations": iterations, "decisions": decisions, "epochs": epochs,
                   "batch_size": batch_size, "learning_rate": learning_rate,
                   "labelled_decisions": int(sum(len(a) for a in xs))},
        "wall_time_s": round(wall, 1),
        "cpu_time_s": round(cpu, 1),
        "n_envs": hp["n_envs"],
        "action_repeat": hp["action_repeat"],
        "frame_stack": hp["frame_stack"],
        "env_steps": total * hp["action_repeat"],
        "config": config.name,
        "hyperparams": raw,
        "env_kwargs": kwargs,
        "residual": residual,
        "deadband_calibration": calibration,
        "final_eval": rows[-1],
        "best_eval": max(rows, key=lambda r: r["return_mean"]),
        "eval": {"episodes": eval_episodes, "seed": EVAL_SEED, "every": "iteration",
                 "heuristics": references},
        "versions": _versions(),
    }
    (out / "run.json").write_text(json.dumps(info, indent=1, default=str) + "\n")
    plot_learning_curve(rows, out / "learning_curve.png",
                        f"DAgger from {KnownMassTeacher.name}, seed {seed}",
                        hp["action_repeat"], references)
    venv.close()
    return out


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m agents.distil",
                                     description=__doc__.splitlines()[0])
    parser.add_argument("--config", default=str(DEFAULT_CONFIG), metavar="FILE",
                        help="rl-zoo3-format YAML with a ResidualWrapper entry (default "
                             "agents/hyperparams/dagger-mass.yml)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--iterations", type=int, default=10, metavar="N")
    parser.add_argument("--decisions", type=int, default=256, metavar="N",
                        help="decisions of every lander per iteration")
    parser.add_argument("--epochs", type=int, default=16, metavar="N")
    parser.add_argument("--batch-size", type=int, default=2048, metavar="N")
    parser.add_argument("--learning-rate", type=float, default=1e-3, metavar="LR")
    parser.add_argument("--teacher-delay", type=int, metavar="STEPS",
                        help="control steps after touchdown before the teacher knows the mass "
                             "(default: the frame skip)")
    parser.add_argument("--env-kwargs", nargs="*", default=[], metavar="KEY:VALUE")
    parser.add_argument("--out", metavar="DIR", help="output folder (default "
                        "runs/dagger_seedS/final)")
    parser.add_argument("--eval-episodes", type=int, default=100, metavar="N")
    parser.add_argument("--deadband-quantile", type=float, default=0.99, metavar="Q",
                        help="a mass correction's deadband: this quantile of the student's "
                             "corrections at the law's own mass (default 0.99; -1: none)")
    parser.add_argument("-v", "--verbose", type=int, default=1)
    args = parser.parse_args(argv)
    shown = list(sys.argv[1:] if argv is None else argv)
    command = "python -m agents.distil " + " ".join(shlex.quote(a) for a in shown)
    try:
        out = distil(config=args.config, seed=args.seed, iterations=args.iterations,
                     decisions=args.decisions, epochs=args.epochs, batch_size=args.batch_size,
                     learning_rate=args.learning_rate, teacher_delay=args.teacher_delay,
                     env_kwargs=parse_env_kwargs(args.env_kwargs), out=args.out,
                     eval_episodes=args.eval_episodes,
                     deadband_quantile=(None if args.deadband_quantile < 0
                                        else args.deadband_quantile),
                     verbose=args.verbose, command=command)
    except ValueError as exc:
        parser.error(str(exc))
    print(f"saved {out / 'model.zip'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
