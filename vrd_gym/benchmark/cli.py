"""The benchmark's command lines: ``vrd-gym evaluate`` and ``vrd-gym oracle``.

::

    vrd-gym evaluate                                  # every policy, every scenario group
    vrd-gym evaluate --policies passive-vrd,constant-force,ppo --suite table5 --episodes 500
    vrd-gym evaluate --json                           # one JSON object on stdout
    vrd-gym evaluate --out results                    # also CSV, a Markdown report, figures
    vrd-gym oracle --episodes 20                      # the suite's oracle, with statistics
    vrd-gym evaluate --backend ray                    # the landings as tasks of a local Ray
    vrd-gym oracle --backend ray --address auto       # the optimisations on a running cluster

The options are added to a parser by :func:`add_arguments` (``python -m agents.evaluate`` uses
them too) and run by :func:`run_from_args`, which raises ValueError naming the option of a bad
value before anything runs.
"""

from __future__ import annotations

import importlib.util
import json
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from ..atomic import atomic_write_text, check_writable_file, check_writable_folder
from ..jsonsafe import json_safe
from ..policies import OraclePolicy, resolve_policies
from ..policies.agent import DEFAULT_AGENTS_DIR, shipped_agents
from ..policies.oracle import DEFAULT_ORACLE_EPISODES, OracleSettings
from .backend import BACKENDS, Backend, make_backend
from .report import print_tables, to_json, write_report
from .runner import TASK_EPISODES, evaluate, oracle_suite
from .suite import DEFAULT_EPISODES, SUITES

__all__ = [
    "add_arguments",
    "add_backend_arguments",
    "add_oracle_arguments",
    "backend_from_args",
    "check_backend_args",
    "run_from_args",
    "run_oracle_from_args",
]


def add_backend_arguments(parser: Any) -> None:
    """``--backend``, ``--address`` and ``--num-cpus``: where the tasks run."""
    parser.add_argument("--backend", default="local", choices=BACKENDS,
                        help="run the tasks in this process (local, the default) or as Ray "
                             "tasks (ray: a local Ray, or the cluster at --address)")
    parser.add_argument("--address", metavar="ADDR",
                        help="a running Ray cluster (auto, HOST:6379 or ray://HOST:10001) for "
                             "--backend ray; default: start a local Ray")
    parser.add_argument("--num-cpus", type=int, metavar="N",
                        help="CPUs of a local Ray (default: the machine's)")


def check_backend_args(args: Any) -> None:
    """ValueError naming the option of a bad :func:`add_backend_arguments` value (before any
    long run)."""
    if args.address is not None and args.backend != "ray":
        raise ValueError(f"--address: needs --backend ray; got --backend {args.backend}")
    if args.num_cpus is not None and args.num_cpus < 1:
        raise ValueError(f"--num-cpus: must be at least 1; got {args.num_cpus}")
    if args.num_cpus is not None and args.backend != "ray":
        raise ValueError(f"--num-cpus: needs --backend ray; got --backend {args.backend}")
    if args.backend == "ray" and importlib.util.find_spec("ray") is None:
        raise ValueError("--backend: ray needs Ray: pip install 'vrd-gym[ray]'")


def backend_from_args(args: Any) -> Backend:
    """The backend the parsed :func:`add_backend_arguments` options name (checked with
    :func:`check_backend_args`)."""
    check_backend_args(args)
    try:
        return make_backend(args.backend, address=args.address, num_cpus=args.num_cpus)
    except ImportError as exc:
        raise ValueError(f"--backend: {exc}") from None


def _env_argument(parser: Any) -> None:
    parser.add_argument("--env", default="vrd", choices=list(SUITES),
                        help="the environment whose suite runs (default vrd: the VRD lander)")


def add_arguments(parser: Any) -> None:
    """The options of ``vrd-gym evaluate`` and ``python -m agents.evaluate``."""
    _env_argument(parser)
    parser.add_argument("--policies", default="all", metavar="LIST",
                        help="comma-separated policy names, model files, module:attr, or the "
                             "groups all, baselines, heuristics, agents, oracles (default all)")
    groups = "; ".join(f"--env {name}: {', '.join(s.groups)}" for name, s in SUITES.items())
    parser.add_argument("--suite", default="all", metavar="GROUP",
                        help=f"scenario group(s): all or, {groups} (default all)")
    parser.add_argument("--episodes", type=int, default=DEFAULT_EPISODES, metavar="N",
                        help=f"episodes of a randomised group (default {DEFAULT_EPISODES})")
    parser.add_argument("--agents-dir", default=str(DEFAULT_AGENTS_DIR), metavar="DIR",
                        help="where the shipped agents are (default agents/pretrained)")
    parser.add_argument("--oracle-episodes", type=int, default=DEFAULT_ORACLE_EPISODES,
                        metavar="N",
                        help="episodes of a randomised group the oracles run, the first ones "
                             f"(default {DEFAULT_ORACLE_EPISODES}; each is an optimisation, "
                             "cached)")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument("--out", metavar="DIR",
                        help="write CSV, REPORT.md and figures here (a folder written whole at "
                             "the end: an interrupted run leaves none; checked before the run)")
    add_backend_arguments(parser)
    parser.add_argument("--task-episodes", type=int, default=TASK_EPISODES, metavar="N",
                        help="landings of one task (one batched rollout of a policy on a case; "
                             f"default {TASK_EPISODES}); the results do not depend on the "
                             "backend")


def _check_agents_dir(args: Any) -> None:
    """``--agents-dir``: a folder when given (or when ``--policies`` asks for the agents), and
    one that holds agents when ``--policies`` names the group ``agents``."""
    folder = Path(args.agents_dir)
    names = [n.strip() for n in str(args.policies).split(",")]
    wants = "agents" in names
    if (wants or str(args.agents_dir) != str(DEFAULT_AGENTS_DIR)) and not folder.is_dir():
        raise ValueError(f"--agents-dir: {args.agents_dir!r} is not a folder (it should hold "
                         "one sub-folder per agent, each with a model.zip)")
    if wants and not shipped_agents(folder):
        raise ValueError(f"--policies agents: --agents-dir {args.agents_dir!r} holds no agent "
                         "(a sub-folder with a model.zip)")


def _suite_groups(args: Any) -> tuple[Any, list[Any]]:
    """The suite ``--env`` names and the groups ``--suite`` picks from it (ValueError naming
    ``--suite`` on a bad pick)."""
    suite = SUITES[args.env]
    try:
        return suite, suite.resolve(args.suite)
    except ValueError as exc:
        raise ValueError(f"--suite: {exc}") from None


def run_from_args(args: Any, command: str = "vrd-gym evaluate") -> int:
    """Run the benchmark from parsed :func:`add_arguments` options; raises ValueError on a bad
    option value (with the option's name), every one before anything runs: the groups, the
    policies (their model files loaded), the agents' folder, the ``--out`` folder."""
    if args.episodes < 1:
        raise ValueError(f"--episodes: must be at least 1; got {args.episodes}")
    if args.oracle_episodes < 1:
        raise ValueError(f"--oracle-episodes: must be at least 1; got {args.oracle_episodes}")
    if args.task_episodes < 1:
        raise ValueError(f"--task-episodes: must be at least 1; got {args.task_episodes}")
    check_backend_args(args)
    suite, groups = _suite_groups(args)
    _check_agents_dir(args)
    if args.out is not None:
        check_writable_folder(args.out, "--out")
    try:
        policies = resolve_policies(args.policies, args.agents_dir, suite.env_id)
    except ValueError as exc:
        raise ValueError(f"--policies: {exc}") from None
    if not policies:
        raise ValueError(f"--policies: {args.policies!r} gives no policy")
    for p in policies:
        if p.kind == "oracle":
            p.max_episodes = args.oracle_episodes
    log = (lambda msg: print(msg, file=sys.stderr)) if args.json else None
    with backend_from_args(args) as backend:
        ev = evaluate(policies, groups, suite=suite, episodes=args.episodes,
                      record_nominal=args.out is not None, progress=log, backend=backend,
                      task_episodes=args.task_episodes)
    if args.json:
        print(json.dumps(to_json(ev), allow_nan=False))
    else:
        print_tables(ev)
    if args.out:
        report = write_report(ev, args.out, command)
        print(f"wrote {report} (with CSV, JSON and figures)", file=sys.stderr if args.json
              else sys.stdout)
    return 0


def add_oracle_arguments(parser: Any) -> None:
    """The options of ``vrd-gym oracle``."""
    _env_argument(parser)
    parser.add_argument("--episodes", type=int, default=DEFAULT_ORACLE_EPISODES, metavar="N",
                        help="landings of a randomised scenario (default "
                             f"{DEFAULT_ORACLE_EPISODES})")
    parser.add_argument("--suite", default="all", metavar="GROUP",
                        help="scenario group(s), comma-separated, or all")
    parser.add_argument("--spring", default="vrd", metavar="SPRING",
                        help="the leg's spring model (default vrd; linear for oracle-linear)")
    parser.add_argument("--no-cache", action="store_true", help="optimise again, store nothing")
    parser.add_argument("--json", metavar="FILE",
                        help="write every landing's statistics here (checked before the run)")
    add_backend_arguments(parser)


def run_oracle_from_args(args: Any) -> int:
    """The oracle of every landing of the suite, with its statistics (``vrd-gym oracle``)."""
    if args.episodes < 1:
        raise ValueError(f"--episodes: must be at least 1; got {args.episodes}")
    if args.env != "vrd":
        raise ValueError(f"--env: vrd-gym oracle runs the VRD lander's suite (vrd); got "
                         f"{args.env!r}: the planar oracle runs within `vrd-gym evaluate --env "
                         "planar --policies planar-oracle`, cached per landing")
    check_backend_args(args)
    suite, groups = _suite_groups(args)
    try:
        oracle = OraclePolicy(spring=args.spring)
    except ValueError as exc:
        raise ValueError(f"--spring: {exc}") from None
    if args.json:
        check_writable_file(args.json, "--json")
    t0 = time.perf_counter()
    with backend_from_args(args) as backend:
        rows = oracle_suite(groups, suite=suite, episodes=args.episodes,
                            settings=OracleSettings(), cache=not args.no_cache, oracle=oracle,
                            backend=backend)
    wall = time.perf_counter() - t0
    out: list[dict[str, Any]] = []
    for group, case, i, r in rows:
        h_name, h_ret = r.best_heuristic
        out.append({"group": group, "case": case, "episode": i, "key": r.key,
                    "return": r.episode_return,
                    "best_heuristic": h_name, "heuristic_return": h_ret, "base": r.base,
                    "evaluations": r.evaluations, "generations": r.generations,
                    "converged_generation": r.converged_generation(),
                    "optimise_time_s": r.wall_time_s, "from_cache": r.from_cache})
    fresh = list({o["key"]: o for o in out if not o["from_cache"]}.values())  # identical once
    print(f"{'group':<12} {'case':<10} {'ep':>3} {oracle.name:>9} {'heuristic':>10} "
          f"{'best heuristic':<28} {'evals':>6} {'gens':>5} {'conv':>5} {'time':>6}")
    for o in out:
        print(f"{o['group']:<12} {o['case']:<10} {o['episode']:>3} {o['return']:>9.4f} "
              f"{o['heuristic_return']:>10.4f} {o['best_heuristic']:<28} {o['evaluations']:>6} "
              f"{o['generations']:>5} {o['converged_generation']:>5} "
              f"{o['optimise_time_s']:>5.1f}s")
    gain = [o["return"] - o["heuristic_return"] for o in out]
    print(f"\n{len(out)} landings ({len(fresh)} optimised now, the others identical or from "
          "the cache) in "
          f"{wall:.1f} s; {oracle.name} - best heuristic: mean {np.mean(gain):+.4f}, "
          f"min {np.min(gain):+.4f}, max {np.max(gain):+.4f}")
    if fresh:
        print(f"optimised now: {np.mean([o['evaluations'] for o in fresh]):.0f} episodes "
              f"simulated per landing on average, "
              f"{np.mean([o['generations'] for o in fresh]):.1f} generations, within 1e-3 of "
              f"the final return after {np.mean([o['converged_generation'] for o in fresh]):.1f}")
    if args.json:
        atomic_write_text(args.json, json.dumps(json_safe(out), indent=1) + "\n")
    return 0
