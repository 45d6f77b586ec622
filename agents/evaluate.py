"""Evaluate policies on the benchmark: ``python -m agents.evaluate`` (same as ``vrd-gym evaluate``).

    python -m agents.evaluate                                   # everything, tables on stdout
    python -m agents.evaluate --policies ppo,constant-force --suite table5 --episodes 500
    python -m agents.evaluate --policies runs/ppo_seed1/final --json
    python -m agents.evaluate --out results

Everything happens in :mod:`vrd_gym.benchmark`; this module only points ``--agents-dir`` at the
agents shipped in this repository (``agents/pretrained``), wherever it is run from.
"""

from __future__ import annotations

import argparse
import shlex
import sys
from collections.abc import Sequence
from pathlib import Path

from vrd_gym.benchmark.cli import add_arguments, run_from_args

PRETRAINED = Path(__file__).resolve().parent / "pretrained"


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m agents.evaluate",
                                     description=__doc__.splitlines()[0])
    add_arguments(parser)
    parser.set_defaults(agents_dir=str(PRETRAINED))
    args = parser.parse_args(argv)
    shown = list(sys.argv[1:] if argv is None else argv)
    try:
        return run_from_args(args, "python -m agents.evaluate " + shlex.join(shown))
    except ValueError as exc:
        parser.exit(2, f"{parser.prog}: error: {exc}\n")


if __name__ == "__main__":
    raise SystemExit(main())
