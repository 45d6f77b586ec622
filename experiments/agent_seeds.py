"""Every seed of a trained variant on the benchmark: each run against the best heuristic of its
leg, per group, and the interquartile mean over the seeds.

    python -m experiments.agent_seeds VARIANT=RUN_DIR[,RUN_DIR...] [VARIANT=...]
                                      [--episodes 200] [--out results/agent_seeds]
                                      [--env vrd|planar] [--suite GROUP[,GROUP...]]

Each run (a folder of ``python -m agents.train`` or ``python -m agents.distil``) is evaluated
with the heuristics on the benchmark's groups (:mod:`vrd_gym.benchmark`). Per run and group:
the difference of mean returns, run minus the best heuristic of its leg there, with its paired
bootstrap 95 % interval (:func:`vrd_gym.benchmark.against_best_heuristics`). Per variant and
group: the IQM over its seeds of that difference with two intervals, the paired bootstrap over
the landings (:func:`~vrd_gym.benchmark.stats.iqm_of_runs`: every seed and the heuristic on the
same landings) and the bootstrap over the seeds (:func:`~vrd_gym.benchmark.stats.iqm_interval`).
The run each variant ships is picked by its own rule before this is run (the training-domain
evaluation of ``run.json``'s ``final_eval``); its column here says which.

Writes ``seeds.md``, ``seeds.json`` to ``--out``.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from vrd_gym.benchmark import SUITES, against_best_heuristics, evaluate
from vrd_gym.benchmark.report import _paired_returns
from vrd_gym.benchmark.stats import iqm_interval, iqm_of_runs
from vrd_gym.jsonsafe import json_safe
from vrd_gym.policies import load_agent, resolve_policies


def _variants(specs: Sequence[str]) -> dict[str, list[Path]]:
    out: dict[str, list[Path]] = {}
    for spec in specs:
        name, sep, dirs = spec.partition("=")
        if not sep or not name or not dirs:
            raise ValueError(f"expected VARIANT=RUN_DIR[,RUN_DIR...]; got {spec!r}")
        paths = [Path(d) for d in dirs.split(",") if d]
        for p in paths:
            if not (p / "model.zip").is_file():
                raise ValueError(f"{name}: no model.zip in {p}")
        out[name] = paths
    return out


def run(variants: dict[str, list[Path]], episodes: int = 200, env: str = "vrd",
        groups: str = "all") -> dict[str, Any]:
    """Evaluate every run on the suite ``env``'s ``groups``; returns the per-run rows and the
    per-variant IQM rows."""
    suite = SUITES[env]
    policies = resolve_policies("heuristics", None, suite.env_id)
    names: dict[str, tuple[str, Path, float]] = {}
    for variant, paths in variants.items():
        for p in paths:
            info = json.loads((p / "run.json").read_text())
            name = f"{variant}/seed{info['seed']}"
            policies.append(load_agent(p, name=name))
            names[name] = (variant, p, float(info["final_eval"]["return_mean"]))
    ev = evaluate(policies, suite.resolve(groups), suite=suite, episodes=episodes,
                  progress=lambda msg: print(f"  {msg}", file=sys.stderr))
    rows = against_best_heuristics(ev)
    for r in rows:
        r["variant"], path, r["train_eval"] = names[r["agent"]]
        r["run"] = str(path)
    picks = {v: max((r for r in rows if r["variant"] == v), key=lambda r: r["train_eval"])["agent"]
             for v in variants}
    summary = []
    for variant in variants:
        for group in ev.groups:
            mine = [r for r in rows if r["variant"] == variant and r["scenario"] == group.name]
            heuristic = mine[0]["heuristic"]
            best = ev.result(heuristic, group.name) if heuristic else None
            runs = [_paired_returns(ev.result(r["agent"], group.name), best)[0] for r in mine]
            ref = _paired_returns(ev.result(mine[0]["agent"], group.name), best)[1]
            value, lo, hi = iqm_of_runs(runs, ref)
            _, slo, shi = iqm_interval([r["difference"] for r in mine])
            summary.append({"variant": variant, "scenario": group.name, "heuristic": heuristic,
                            "seeds": len(mine), "iqm": value, "ci_low": lo, "ci_high": hi,
                            "seeds_ci_low": slo, "seeds_ci_high": shi,
                            "per_seed": [r["difference"] for r in mine],
                            "pick": picks[variant]})
    return {"episodes": episodes, "rows": rows, "iqm": summary, "picks": picks}


def markdown(result: dict[str, Any]) -> list[str]:
    lines = ["Each run against the best heuristic of its leg (difference of mean returns, run "
             "minus heuristic, paired bootstrap 95 % interval; one landing: exact). The pick "
             "of each variant (its best training-domain evaluation) is marked *.", "",
             "| run | training-domain evaluation | group | best heuristic | Δ return [95 % CI] "
             "| verdict |", "|---|---:|---|---|---:|---|"]
    for r in result["rows"]:
        mark = " *" if r["agent"] in result["picks"].values() else ""
        ci = "" if r["n_pairs"] == 1 else f" [{r['ci_low']:+.3f}, {r['ci_high']:+.3f}]"
        lines.append(f"| {r['agent']}{mark} | {r['train_eval']:.3f} | {r['scenario']} | "
                     f"{r['heuristic']} | {r['difference']:+.3f}{ci} | {r['verdict']} |")
    lines += ["", "The IQM over the seeds of the difference, with the paired bootstrap 95 % "
              "interval over the landings and the bootstrap 95 % interval over the seeds:", "",
              "| variant | group | seeds | IQM Δ return | over the landings | over the seeds "
              "| per seed |", "|---|---|---:|---:|---:|---:|---|"]
    for s in result["iqm"]:
        per = ", ".join(f"{d:+.3f}" for d in s["per_seed"])
        # one landing per group (the nominal drop): no interval over the landings, exact
        landings = ("exact" if not (math.isfinite(s["ci_low"]) and math.isfinite(s["ci_high"]))
                    else f"[{s['ci_low']:+.3f}, {s['ci_high']:+.3f}]")
        lines.append(f"| {s['variant']} | {s['scenario']} | {s['seeds']} | {s['iqm']:+.3f} | "
                     f"{landings} | "
                     f"[{s['seeds_ci_low']:+.3f}, {s['seeds_ci_high']:+.3f}] | {per} |")
    return lines


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m experiments.agent_seeds",
                                     description=__doc__.splitlines()[0])
    parser.add_argument("variants", nargs="+", metavar="VARIANT=RUN_DIR[,RUN_DIR...]")
    parser.add_argument("--episodes", type=int, default=200, metavar="N")
    parser.add_argument("--out", type=Path, default=Path("results") / "agent_seeds",
                        metavar="DIR")
    parser.add_argument("--env", choices=tuple(SUITES), default="vrd",
                        help="the benchmark suite (default vrd)")
    parser.add_argument("--suite", default="all", metavar="GROUP[,GROUP...]",
                        help="the suite's groups (default all)")
    args = parser.parse_args(argv)
    try:
        SUITES[args.env].resolve(args.suite)
    except ValueError as exc:
        parser.error(str(exc))
    if args.episodes < 1:
        parser.error(f"--episodes must be at least 1; got {args.episodes}")
    try:
        variants = _variants(args.variants)
    except ValueError as exc:
        parser.error(str(exc))
    import torch  # noqa: PLC0415 - the agents' dependency, loaded with them

    torch.set_num_threads(1)
    result = run(variants, args.episodes, args.env, args.suite)
    lines = markdown(result)
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "seeds.md").write_text("\n".join(lines) + "\n")
    (args.out / "seeds.json").write_text(json.dumps(json_safe(result), indent=1) + "\n")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
