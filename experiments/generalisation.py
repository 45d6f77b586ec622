"""The shipped agents and the best heuristics outside the training ranges: where each breaks.

    python -m experiments.generalisation [--episodes 200] [--policies agents,heuristics]
                                         [--out results/generalisation]

Every agent of ``agents/pretrained`` was trained on the Table 5 ranges of chassis mass
(0.47-1.88 kg), gravity (0.98-11.77 m/s²), ground stiffness (2000-8000 N/m) and friction
(0-0.6), drop heights of 0.1-1 m and noise-free sensors. Each condition here draws the Table 5
ranges as the benchmark's ``table5`` group does (H = 0.5 m) but moves one setting outside
them: heavier and lighter landers, stiffer and softer ground, lower and higher gravity, a higher
drop, noisy sensors, a slower damper. Each agent is compared with the best heuristic of its own
leg in that condition (the heuristic of that leg with the highest mean return there) on the
same landings: the difference of mean returns with its paired bootstrap 95 % interval
(:func:`vrd_gym.benchmark.against_best_heuristics`). The slower damper is the environment's
first-order lag between the command and the damping (``damper_time_constant``, off in
training): 20 ms, the slow end of the few to tens of milliseconds a magnetorheological damper
takes.

Writes ``generalisation.md`` (the table), ``generalisation.csv`` and ``generalisation.json``
to ``--out``.
"""

from __future__ import annotations

import argparse
import csv
import json
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from vrd_gym.benchmark import Scenario, ScenarioGroup, against_best_heuristics, evaluate
from vrd_gym.benchmark.report import heuristics_markdown
from vrd_gym.envs import EnvConfig
from vrd_gym.envs.domain import TABLE5_RANGES
from vrd_gym.jsonsafe import json_safe
from vrd_gym.policies import resolve_policies

PRETRAINED = Path(__file__).resolve().parent.parent / "agents" / "pretrained"

#: The conditions: name, what is outside the training ranges, environment settings on top of
#: the Table 5 draws (a domain entry replaces its range).
CONDITIONS: tuple[tuple[str, str, dict[str, Any]], ...] = (
    ("table5", "none (the benchmark's table5 group: inside the ranges)", {}),
    ("heavier", "chassis mass 2.5 kg (trained: up to 1.88)", {"lander_mass_kg": 2.5}),
    ("lighter", "chassis mass 0.3 kg (trained: from 0.47)", {"lander_mass_kg": 0.3}),
    ("stiffer-ground", "ground stiffness 16000 N/m (trained: up to 8000)",
     {"ground_stiffness_N_per_m": 16000.0}),
    ("softer-ground", "ground stiffness 1000 N/m (trained: from 2000)",
     {"ground_stiffness_N_per_m": 1000.0}),
    ("ceres", "gravity 0.28 m/s² (Ceres; trained: from 0.98)", {"gravity_m_s2": 0.28}),
    ("higher-gravity", "gravity 15 m/s² (trained: up to 11.77)", {"gravity_m_s2": 15.0}),
    ("higher-drop", "drop height 1.5 m (trained: up to 1 m)", {"drop_height": 1.5}),
    ("sensor-noise", "sensor noise 0.02 of each channel's scale (trained: none)",
     {"sensor_noise": 0.02}),
    ("more-sensor-noise", "sensor noise 0.05 (trained: none)", {"sensor_noise": 0.05}),
    ("slower-damper", "damper lag 20 ms (trained: none, the command acts at once)",
     {"damper_time_constant": 0.02}),
)

#: The seed of the first landing of every condition (apart from the benchmark's).
SEED = 7000


def condition_groups(names: Sequence[str] | None = None) -> list[ScenarioGroup]:
    """The conditions as scenario groups (one randomised case each), all or ``names``."""
    groups = []
    for name, what, changes in CONDITIONS:
        if names is not None and name not in names:
            continue
        domain = dict(TABLE5_RANGES)
        env: dict[str, Any] = {"drop_height": 0.5}
        for key, value in changes.items():
            if key in domain or key == "lander_mass_kg":
                domain[key] = value
            else:
                env[key] = value
        config = EnvConfig(domain=domain, **env)
        groups.append(ScenarioGroup(name, what, (Scenario(name, config, SEED),)))
    if names is not None:
        unknown = sorted(set(names) - {g.name for g in groups})
        if unknown:
            raise ValueError(f"--conditions: unknown {', '.join(unknown)}; valid: "
                             f"{', '.join(c[0] for c in CONDITIONS)}")
    return groups


def run(policies: str = "agents,heuristics", episodes: int = 200,
        conditions: Sequence[str] | None = None,
        agents_dir: str | Path = PRETRAINED) -> tuple[list[dict[str, Any]], list[str]]:
    """Every policy on every condition; returns the rows of
    :func:`~vrd_gym.benchmark.against_best_heuristics` (with each condition's description)
    and the Markdown table."""
    if episodes < 1:
        raise ValueError(f"--episodes: must be at least 1; got {episodes}")
    groups = condition_groups(conditions)
    ev = evaluate(resolve_policies(policies, agents_dir), groups, episodes=episodes,
                  progress=lambda msg: print(f"  {msg}", file=sys.stderr))
    rows = against_best_heuristics(ev)
    what = {g.name: g.title for g in groups}
    for r in rows:
        r["condition"] = what[r["scenario"]]
        agent = ev.result(r["agent"], r["scenario"])
        best = ev.result(r["heuristic"], r["scenario"]) if r["heuristic"] else None
        r["agent_return"] = agent.metrics["return_mean"] if agent else float("nan")
        r["heuristic_return"] = best.metrics["return_mean"] if best else float("nan")
        r["agent_bottom_out"] = agent.metrics["bottom_out_rate"] if agent else float("nan")
        r["heuristic_bottom_out"] = best.metrics["bottom_out_rate"] if best else float("nan")
    lines = [f"Conditions outside the training ranges, {episodes} landings each (seeds from "
             f"{SEED}; the Table 5 ranges for the rest, H = 0.5 m):", ""]
    lines += [f"* `{g.name}`: {g.title}" for g in groups] + [""]
    lines += heuristics_markdown(ev)
    return rows, lines


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m experiments.generalisation",
                                     description=__doc__.splitlines()[0])
    parser.add_argument("--policies", default="agents,heuristics", metavar="LIST",
                        help="as vrd-gym evaluate takes them (default agents,heuristics)")
    parser.add_argument("--episodes", type=int, default=200, metavar="N")
    parser.add_argument("--conditions", metavar="LIST",
                        help="comma-separated condition names (default all)")
    parser.add_argument("--agents-dir", default=str(PRETRAINED), metavar="DIR")
    parser.add_argument("--out", type=Path, default=Path("results") / "generalisation",
                        metavar="DIR")
    args = parser.parse_args(argv)
    names = args.conditions.split(",") if args.conditions else None
    try:
        rows, lines = run(args.policies, args.episodes, names, args.agents_dir)
    except ValueError as exc:
        parser.exit(2, f"{parser.prog}: error: {exc}\n")
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "generalisation.md").write_text("\n".join(lines) + "\n")
    keys = ["scenario", "condition", "agent", "leg", "heuristic", "agent_return",
            "heuristic_return", "difference", "ci_low", "ci_high", "verdict", "n_pairs",
            "agent_bottom_out", "heuristic_bottom_out"]
    with open(args.out / "generalisation.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=keys, extrasaction="ignore")
        w.writeheader()
        w.writerows(rows)
    (args.out / "generalisation.json").write_text(
        json.dumps(json_safe({"episodes": args.episodes, "rows": rows}), indent=1,
                   allow_nan=False) + "\n")
    print("\n".join(lines))
    print(f"wrote {args.out / 'generalisation.md'}, .csv and .json", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
