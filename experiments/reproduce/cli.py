"""The command line: ``python -m experiments.reproduce [--quick] [--only ...] [--out DIR] [--json]
[--sample-figures DIR] [--backend ray [--address ADDR]]``."""

from __future__ import annotations

import argparse
import json
import shutil
import sys
from collections.abc import Sequence
from pathlib import Path

from vrd_gym.benchmark.cli import add_backend_arguments, backend_from_args

from .context import TASK_LANDINGS
from .rollouts import DEFAULT_ROLLOUT_POLICIES
from .runner import SECTIONS, run

__all__ = ["SAMPLE_FIGURES", "main"]

#: Figures copied by ``--sample-figures`` (the README's sample).
SAMPLE_FIGURES = (
    "fig6_vrd_profile.png",
    "fig10_energy_time_histories.png",
    "fig11_max_deceleration_maps.png",
    "fig12_leg_mass_series.png",
)


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m experiments.reproduce``: parse the flags, run, print a line (or the JSON)."""
    argv = list(sys.argv[1:] if argv is None else argv)
    ap = argparse.ArgumentParser(
        prog="python -m experiments.reproduce",
        description="Reproduce the paper's Tables 2 and 4, Figures 6 and 8-12 and the design "
                    "optimisation, side by side with the paper.")
    ap.add_argument("--only", default="", metavar="SECTIONS",
                    help=f"comma-separated subset of: {', '.join(SECTIONS)}")
    ap.add_argument("--out", default="results/reproduction", metavar="DIR",
                    help="output directory (default results/reproduction)")
    ap.add_argument("--json", action="store_true", help="print the result as one JSON object")
    ap.add_argument("--quick", action="store_true", help="coarse grids and step (under a minute)")
    ap.add_argument("--seed", type=int, default=1, help="seed of the optimiser (default 1)")
    ap.add_argument("--no-progress", action="store_true", help="no progress bars")
    ap.add_argument("--policies", default=None, metavar="LIST",
                    help="comma-separated policies of the rollouts section: baseline, heuristic "
                         "or shipped-agent names, model files, all, baselines, heuristics, "
                         "agents, or module:attribute (default: "
                         + ",".join(DEFAULT_ROLLOUT_POLICIES) + " and every shipped agent)")
    ap.add_argument("--sample-figures", metavar="DIR", default=None,
                    help="also copy the README's sample figures into DIR")
    add_backend_arguments(ap)
    ap.add_argument("--task-landings", type=int, default=None, metavar="N",
                    help=f"drops of one task of Figure 11's maps (default {TASK_LANDINGS}); "
                         "the results do not depend on it")
    args = ap.parse_args(argv)
    sections = [s.strip() for s in args.only.split(",") if s.strip()]
    try:
        with backend_from_args(args) as backend:
            result = run(sections or None, args.out, quick=args.quick, seed=args.seed,
                         progress=not args.no_progress, policies=args.policies, argv=argv,
                         backend=backend, task_landings=args.task_landings)
    except ValueError as exc:
        ap.error(str(exc))
    if args.sample_figures:
        dest = Path(args.sample_figures)
        dest.mkdir(parents=True, exist_ok=True)
        for name in SAMPLE_FIGURES:
            src = Path(args.out) / name
            if src.exists():
                shutil.copyfile(src, dest / name)
    if args.json:
        sys.stdout.write(json.dumps(result) + "\n")
    else:
        print(f"wrote {Path(args.out) / 'REPORT.md'} ({result['reproduced_within_2_percent']} of "
              f"{result['compared']} compared numbers within 2 %) in {result['wall_time_s']:.1f} s",
              file=sys.stderr)
    return 0

