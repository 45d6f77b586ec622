"""The project's main job (``make demo``): every policy on the evaluation benchmark.

    python -m experiments.demo [--out results] [--episodes 200] [--oracle-episodes 20]

Runs every passive baseline (:mod:`vrd_gym.baselines`), every heuristic controller
(:mod:`vrd_gym.heuristics`), every agent shipped in ``agents/pretrained`` and the oracle
(:mod:`vrd_gym.oracle`: the trajectory-optimised bound of the damper and the ratchet, on the
first ``--oracle-episodes`` landings of a randomised group; cached under ``.cache/oracle``, or
``$VRD_GYM_CACHE``, so a second run is fast) on the fixed, seeded scenario suite of
:mod:`vrd_gym.evaluation` (the nominal drop, the Table 5 randomised domain, the gravity presets,
the drop-height sweep), prints one table per scenario group and the
comparison of the best agent with every other policy on the randomised domain, and writes the
report (``REPORT.md``, ``results.csv``, ``cases.csv``, ``results.json`` and the figures) to
``--out``, then the oracle figure (:mod:`experiments.oracle_figure`: ``oracle_schedules.png``
and ``oracle_figure.json``) to the same folder.
"""

from __future__ import annotations

import argparse
import importlib.util
import sys
from collections.abc import Sequence
from pathlib import Path

from experiments import oracle_figure
from vrd_gym.evaluation import DEFAULT_EPISODES, evaluate, print_tables, resolve_policies, \
    write_report
from vrd_gym.oracle import DEFAULT_ORACLE_EPISODES

PRETRAINED = Path(__file__).resolve().parent.parent / "agents" / "pretrained"


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m experiments.demo",
                                     description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("results"), metavar="DIR")
    parser.add_argument("--episodes", type=int, default=DEFAULT_EPISODES, metavar="N",
                        help=f"episodes of a randomised group (default {DEFAULT_EPISODES})")
    parser.add_argument("--oracle-episodes", type=int, default=DEFAULT_ORACLE_EPISODES,
                        metavar="N", help="episodes of a randomised group the oracle runs "
                                          f"(default {DEFAULT_ORACLE_EPISODES})")
    args = parser.parse_args(argv)
    if args.episodes < 1:
        parser.error("--episodes must be at least 1")
    if args.oracle_episodes < 1:
        parser.error("--oracle-episodes must be at least 1")
    groups = ["baselines", "heuristics"]
    if importlib.util.find_spec("stable_baselines3") is not None:
        groups.append("agents")
    else:
        print("stable-baselines3 is not installed: the shipped agents are left out "
              "(pip install -e '.[train]')", file=sys.stderr)
    policies = resolve_policies([*groups, "oracle"], PRETRAINED)
    for p in policies:
        if p.kind == "oracle":
            p.max_episodes = args.oracle_episodes
    ev = evaluate(policies, episodes=args.episodes, record_nominal=True,
                  progress=lambda msg: print(f"  {msg}", file=sys.stderr))
    print_tables(ev)
    shown = " ".join(sys.argv[1:] if argv is None else argv)
    report = write_report(ev, args.out, f"python -m experiments.demo {shown}".strip())
    print(f"wrote {report}, results.csv, cases.csv, results.json and the figures "
          f"({ev.wall_time_s:.0f} s)")
    return oracle_figure.main(["--out", str(args.out), "--agents-dir", str(PRETRAINED)])


if __name__ == "__main__":
    raise SystemExit(main())
