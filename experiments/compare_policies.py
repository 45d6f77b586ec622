"""Two policies on the same landings: the difference of mean returns with its paired interval.

    python -m experiments.compare_policies A B [--env planar] [--suite slopes,lunar]
                                           [--episodes 64] [--json]

Both policies (registered names, or trained agents' folders) run on the benchmark suite's
groups (``--env vrd`` or ``planar``), ``--episodes`` landings per randomised group, the same
landings for both. Per group: each one's mean return and share of failed landings (the planar
lander's tip-over, crash or departure; the first lander's crash), and the mean of A's return
minus B's over the paired landings with its paired bootstrap 95 % interval and the verdict
(``beats`` / ``level with`` / ``loses to``, :func:`vrd_gym.benchmark.stats.verdict`).
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from typing import Any

from vrd_gym.benchmark import SUITES, evaluate
from vrd_gym.benchmark.report import _paired_returns
from vrd_gym.benchmark.stats import paired_difference, verdict
from vrd_gym.jsonsafe import json_safe
from vrd_gym.policies import resolve_policies


def compare_two(a: str, b: str, env: str = "planar", groups: str = "slopes,lunar",
                episodes: int = 64) -> list[dict[str, Any]]:
    """One row per group: both policies' mean return and failure rate, A minus B paired."""
    if a == b:
        raise ValueError(f"A and B are the same policy ({a!r}); name two")
    suite = SUITES[env]
    policies = resolve_policies(f"{a},{b}", None, suite.env_id)
    ev = evaluate(policies, suite.resolve(groups), suite=suite, episodes=episodes)
    rows = []
    for group in ev.groups:
        ra, rb = ev.result(policies[0].name, group.name), ev.result(policies[1].name, group.name)
        x, y = _paired_returns(ra, rb)
        diff, lo, hi = paired_difference(x, y)
        rows.append({"group": group.name, "landings": int(x.size),
                     "a": policies[0].name, "b": policies[1].name,
                     "a_return": ra.metrics["return_mean"], "b_return": rb.metrics["return_mean"],
                     "a_failed": ra.metrics["crash_rate"], "b_failed": rb.metrics["crash_rate"],
                     "difference": diff, "ci_low": lo, "ci_high": hi,
                     "verdict": verdict(lo, hi) if x.size > 1 else
                     ("beats" if diff > 0 else "loses to" if diff < 0 else "level with")})
    return rows


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("a", help="policy A (a name or an agent's folder)")
    ap.add_argument("b", help="policy B")
    ap.add_argument("--env", choices=sorted(SUITES), default="planar")
    ap.add_argument("--suite", default="slopes,lunar", help="groups, comma-separated")
    ap.add_argument("--episodes", type=int, default=64, help="landings per randomised group")
    ap.add_argument("--json", action="store_true", help="print the rows as JSON")
    args = ap.parse_args(argv)
    if args.episodes < 1:
        ap.error(f"--episodes must be at least 1; got {args.episodes}")
    try:
        rows = compare_two(args.a, args.b, args.env, args.suite, args.episodes)
    except ValueError as exc:
        ap.error(str(exc))
    if args.json:
        print(json.dumps(json_safe(rows), indent=1))
        return 0
    for r in rows:
        print(f"{r['group']} ({r['landings']} landings): {r['a']} {r['a_return']:.3f} "
              f"(failed {r['a_failed']:.1%}), {r['b']} {r['b_return']:.3f} (failed "
              f"{r['b_failed']:.1%}); {r['a']} minus {r['b']} {r['difference']:+.3f} "
              f"[{r['ci_low']:+.3f}, {r['ci_high']:+.3f}]: {r['verdict']}", file=sys.stdout)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
