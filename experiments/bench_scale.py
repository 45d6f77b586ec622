"""Scaling out on Ray: the oracle over a benchmark group in this process and on a local Ray, in
the same run, and what a cluster would take.

    python -m experiments.bench_scale                    # table5's 20 oracle landings
    python -m experiments.bench_scale --episodes 6 --num-cpus 2 --no-train --json

Measured, in order:

1. a local Ray's start, and the overhead of a task: ``--overhead-tasks`` tasks that do nothing
   (the first batch also starts the workers and loads the package in each);
2. the oracle of the group's first ``--episodes`` landings (no cache: every landing is an
   optimisation), in this process (:class:`~vrd_gym.benchmark.backend.LocalBackend`) and then
   on the local Ray (one task per landing): both wall times, their ratio, the landings'
   optimisation times, the overhead per task (the Ray run's CPU-seconds beyond the landings'
   own), and that the two give the same schedules and returns, bit for bit;
3. the benchmark's rollouts: every registered policy but the oracles on the group (the cost of
   a task of 200 landings, per policy);
4. unless ``--no-train``: a short PPO run through ``agents.train`` (decisions per second of one
   trial on one core).

The projection then schedules the tasks of the full benchmark (``vrd-gym evaluate --policies
all,oracles``: every policy on every case, the two oracles' landings first) and of a 50-trial
sweep of PPO at the shipped budget on ``--cores`` cores (longest task first, the measured
overhead per task added), from the per-task costs measured here. The machine this runs on is
shared and noisy: the ratios are of runs timed side by side, the projection an estimate.
"""

from __future__ import annotations

import argparse
import heapq
import json
import statistics
import sys
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from vrd_gym.benchmark import SUITE, evaluate, oracle_suite
from vrd_gym.benchmark.backend import LocalBackend, RayBackend
from vrd_gym.benchmark.runner import TASK_EPISODES
from vrd_gym.benchmark.suite import DEFAULT_EPISODES
from vrd_gym.jsonsafe import json_safe
from vrd_gym.policies import OracleSettings, policy_names, resolve_policies
from vrd_gym.policies.oracle import DEFAULT_ORACLE_EPISODES

ROOT = Path(__file__).resolve().parents[1]

#: The shipped PPO's budget (decisions) and the trials of the projected sweep.
SWEEP_TRIALS = 50
SWEEP_DECISIONS = 2_000_000


def nothing(i: int) -> int:
    """A task that does nothing (the overhead of a task is all it costs)."""
    return i


def _schedule(costs: Sequence[float], cores: int, overhead_s: float) -> float:
    """The makespan of tasks of ``costs`` seconds on ``cores`` cores, longest first, each
    task's overhead added."""
    loads = [0.0] * max(cores, 1)
    heapq.heapify(loads)
    for c in sorted(costs, reverse=True):
        heapq.heappush(loads, heapq.heappop(loads) + c + overhead_s)
    return max(loads)


def _train_rate(decisions: int) -> dict[str, float]:
    """One PPO trial's speed (agents.train, the shipped hyperparameters): its set-up (the
    environments, the model, the first evaluation) and its decisions per second after it
    (between the first and the last periodic evaluation)."""
    sys.path.insert(0, str(ROOT))
    # the training scripts (agents/, beside experiments/ on top of the package), with the
    # stable-baselines3 they import
    from agents.train import TrainConfig, train  # noqa: PLC0415

    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        result = train(TrainConfig("ppo", timesteps=decisions, seed=0, log_dir=tmp,
                                   eval_freq=decisions, eval_episodes=20, progress_bar=False,
                                   tensorboard=False))
        wall = time.perf_counter() - t0
    first, last = result.evaluations[0], result.evaluations[-1]
    done = int(last["timesteps"]) - int(first["timesteps"])
    training = float(last["time_s"]) - float(first["time_s"])
    return {"decisions": done, "wall_s": wall, "setup_s": wall - training,
            "decisions_per_s": done / training}


def run(group: str = "table5", episodes: int = DEFAULT_ORACLE_EPISODES,
        num_cpus: int | None = None, overhead_tasks: int = 200, train_decisions: int = 32768,
        cores: int = 100, settings: OracleSettings | None = None,
        policies: str = "all") -> dict[str, Any]:
    """Every measurement and the projection (see the module's docstring); ``policies``: those
    whose rollouts are timed (the projection counts them as the benchmark's)."""
    settings = settings or OracleSettings()
    res: dict[str, Any] = {"group": group, "episodes": episodes, "cores": cores}

    def oracle(backend: Any) -> list[Any]:  # every landing optimised (no cache)
        rows = oracle_suite([SUITE[group]], episodes=episodes, settings=settings, cache=False,
                            progress=False, backend=backend)
        return [r for *_, r in rows]

    # 2a. the oracle in this process (the reference)
    t0 = time.perf_counter()
    local = oracle(LocalBackend())
    res["local_wall_s"] = time.perf_counter() - t0
    res["landings"] = len(local)
    landing_s = [r.wall_time_s for r in local]
    res["landing_s"] = landing_s
    res["landing_s_mean"] = statistics.fmean(landing_s)
    res["landing_s_max"] = max(landing_s)

    # 1. a local Ray: its start, then the overhead of tasks that do nothing
    ray_backend = RayBackend(num_cpus=num_cpus, object_store_memory=256 * 2**20)
    try:
        t0 = time.perf_counter()
        workers = ray_backend.workers  # starts Ray
        res["ray_start_s"] = time.perf_counter() - t0
        res["ray_workers"] = workers
        t0 = time.perf_counter()
        ray_backend.map(nothing, [(i,) for i in range(workers)])
        res["ray_first_tasks_s"] = time.perf_counter() - t0  # the workers start
        t0 = time.perf_counter()
        ray_backend.map(nothing, [(i,) for i in range(overhead_tasks)])
        wall = time.perf_counter() - t0
        res["overhead_per_task_s"] = wall * workers / overhead_tasks
        res["overhead_tasks"] = overhead_tasks

        # 2b. the same landings on the Ray
        t0 = time.perf_counter()
        far = oracle(ray_backend)
        res["ray_wall_s"] = time.perf_counter() - t0
    finally:
        ray_backend.close()
    res["ray_landing_s_sum"] = sum(r.wall_time_s for r in far)
    res["speedup"] = res["local_wall_s"] / res["ray_wall_s"]
    res["ray_overhead_per_task_s"] = max(
        res["ray_wall_s"] * workers - res["ray_landing_s_sum"], 0.0) / len(far)
    res["identical"] = all(
        a.key == b.key and a.episode_return == b.episode_return
        and np.array_equal(a.actions, b.actions) and a.history == b.history
        for a, b in zip(local, far, strict=True))

    # 3. the benchmark's rollouts of a task of the group (every policy but the oracles)
    agents_dir = ROOT / "agents" / "pretrained"
    per_policy: dict[str, float] = {}
    for p in resolve_policies(policies, agents_dir):
        t0 = time.perf_counter()
        evaluate([p], [SUITE[group]], episodes=DEFAULT_EPISODES)
        per_policy[p.name] = time.perf_counter() - t0
    res["rollout_task_s"] = per_policy
    res["rollout_landing_s"] = {k: v / DEFAULT_EPISODES for k, v in per_policy.items()}

    # 4. one trial's training speed
    if train_decisions:
        res["train"] = _train_rate(train_decisions)

    res["projection"] = project(res, cores)
    return res


def project(res: dict[str, Any], cores: int) -> dict[str, Any]:
    """The full benchmark's and a 50-trial sweep's wall time on ``cores`` cores, from the
    per-task costs measured in ``res``."""
    overhead = res["overhead_per_task_s"]
    out: dict[str, Any] = {}
    # the full benchmark: the oracles' landings (one task each, at the optimisation times
    # measured here in turn; identical landings counted twice, an upper bound), then every
    # policy on every case (the oracles' replays at the cheapest policy's cost)
    oracles = policy_names("oracles")
    cases = [sc for g in SUITE.values() for sc in g.scenarios]
    n_oracle = len(oracles) * sum(
        min(DEFAULT_EPISODES if sc.randomised else 1, DEFAULT_ORACLE_EPISODES) for sc in cases)
    measured = res["landing_s"]  # the landings measured here, in turn
    oracle_costs = [measured[i % len(measured)] for i in range(n_oracle)]
    per_landing = list(res["rollout_landing_s"].values())
    n_policies = len(per_landing) + len(oracles)
    rollout_costs = []
    for sc in cases:
        for c in per_landing + [min(per_landing)] * len(oracles):
            n = DEFAULT_EPISODES if sc.randomised else 1
            rollout_costs += [c * min(TASK_EPISODES, n - start)
                              for start in range(0, n, TASK_EPISODES)]
    serial = sum(oracle_costs) + sum(rollout_costs)
    start = res["ray_start_s"] + res["ray_first_tasks_s"]
    cluster = start + _schedule(oracle_costs, cores, overhead) + \
        _schedule(rollout_costs, cores, overhead)
    out["benchmark"] = {"oracle_tasks": len(oracle_costs), "rollout_tasks": len(rollout_costs),
                        "policies": n_policies, "serial_s": serial, "cluster_s": cluster,
                        "longest_task_s": max(max(oracle_costs, default=0.0),
                                              max(rollout_costs, default=0.0))}
    if "train" in res:
        trial_s = res["train"]["setup_s"] + SWEEP_DECISIONS / res["train"]["decisions_per_s"]
        # + the final benchmark group of a trial (one policy's table5 task)
        trial_s += statistics.fmean(res["rollout_task_s"].values())
        out["sweep"] = {"trials": SWEEP_TRIALS, "decisions": SWEEP_DECISIONS,
                        "trial_s": trial_s, "serial_s": trial_s * SWEEP_TRIALS,
                        "cluster_s": start + _schedule([trial_s] * SWEEP_TRIALS, cores,
                                                       overhead)}
    return out


def _fmt(s: float) -> str:
    return f"{s:.1f} s" if s < 120 else f"{s / 60:.1f} min" if s < 7200 else f"{s / 3600:.1f} h"


def report(res: dict[str, Any]) -> str:
    """The run's figures as text."""
    p = res["projection"]
    lines = [
        f"oracle over {res['group']}: {res['landings']} landings (no cache)",
        f"  local (this process):     {res['local_wall_s']:8.1f} s  (landing: mean "
        f"{res['landing_s_mean']:.2f} s, max {res['landing_s_max']:.2f} s)",
        f"  local Ray, {res['ray_workers']} workers:    {res['ray_wall_s']:8.1f} s  "
        f"(local / Ray = {res['speedup']:.2f}; after the Ray's start, {res['ray_start_s']:.1f} s, "
        f"and its workers', {res['ray_first_tasks_s']:.1f} s)",
        f"  identical results: {'yes' if res['identical'] else 'NO'}",
        f"overhead per task: {res['overhead_per_task_s'] * 1e3:.1f} ms (a task doing nothing, "
        f"{res['overhead_tasks']} of them); in the oracle run "
        f"{res['ray_overhead_per_task_s'] * 1e3:.0f} ms of a worker's time per task beyond the "
        "optimisation (a worker's first imports included)",
        f"rollouts of {res['group']} ({DEFAULT_EPISODES} landings, one task per policy): "
        + ", ".join(f"{k} {v:.2f} s" for k, v in res["rollout_task_s"].items()),
    ]
    if "train" in res:
        t = res["train"]
        lines.append(f"one PPO trial: {t['setup_s']:.1f} s of set-up, then {t['decisions']} "
                     f"decisions at {t['decisions_per_s']:.0f} decisions/s (one process)")
    b = p["benchmark"]
    lines += ["", f"projection on {res['cores']} cores (longest task first, the overhead per "
              "task added, the Ray's start included):",
              f"  full benchmark ({b['policies']} policies, {b['oracle_tasks']} oracle "
              f"landings, {b['rollout_tasks']} rollout tasks): {_fmt(b['cluster_s'])} "
              f"(here, serially: {_fmt(b['serial_s'])}; longest task {_fmt(b['longest_task_s'])})"]
    if "sweep" in p:
        s = p["sweep"]
        lines.append(f"  {s['trials']}-trial sweep of PPO at {s['decisions']:,} decisions: "
                     f"{_fmt(s['cluster_s'])} (one trial on one core {_fmt(s['trial_s'])}; "
                     f"serially {_fmt(s['serial_s'])})")
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m experiments.bench_scale",
                                 description=__doc__.splitlines()[0])
    ap.add_argument("--group", default="table5", choices=list(SUITE))
    ap.add_argument("--episodes", type=int, default=DEFAULT_ORACLE_EPISODES,
                    help=f"oracle landings of a randomised case (default "
                         f"{DEFAULT_ORACLE_EPISODES})")
    ap.add_argument("--num-cpus", type=int, help="CPUs of the local Ray (default: the machine's)")
    ap.add_argument("--overhead-tasks", type=int, default=200)
    ap.add_argument("--train-decisions", type=int, default=32768)
    ap.add_argument("--no-train", action="store_true", help="skip the training measurement")
    ap.add_argument("--cores", type=int, default=100, help="the projected cluster's cores")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)
    for name in ("episodes", "overhead_tasks", "train_decisions", "cores"):
        if getattr(args, name) < 1:
            ap.error(f"--{name.replace('_', '-')}: must be at least 1; got {getattr(args, name)}")
    res = run(args.group, args.episodes, args.num_cpus, args.overhead_tasks,
              0 if args.no_train else args.train_decisions, args.cores)
    print(json.dumps(json_safe(res)) if args.json else report(res))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
