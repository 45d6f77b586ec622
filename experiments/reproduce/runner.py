"""Run the sections in order and write REPORT.md and results.json."""

from __future__ import annotations

import json
import math
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from vrd_gym.atomic import atomic_folder, check_writable_folder
from vrd_gym.benchmark.backend import Backend, LocalBackend
from vrd_gym.jsonsafe import json_safe

from . import (
    calibration,
    fig6,
    fig8,
    fig9,
    fig10,
    fig11,
    fig12,
    optimisation,
    rollouts,
    table2,
    table4,
)
from .context import Context, Progress, Settings
from .fit import reference
from .report import display_path, write_report

__all__ = ["SECTIONS", "run"]

#: Every section, in the order it runs and appears in the report; ``--only`` picks a subset.
SECTION_FUNCS: dict[str, Callable[[Context], None]] = {
    "table2": table2.section,
    "table4": table4.section,
    "fig6": fig6.section,
    "fig8": fig8.section,
    "fig9": fig9.section,
    "fig10": fig10.section,
    "fig11": fig11.section,
    "fig12": fig12.section,
    "optimisation": optimisation.section,
    "calibration": calibration.section,
    "rollouts": rollouts.section,
}
SECTIONS: tuple[str, ...] = tuple(SECTION_FUNCS)


def run(sections: Sequence[str] | None = None, out: str | Path = "results/reproduction", *,
        quick: bool = False, seed: int = 1, progress: bool = True,
        policies: str | Sequence[str] | None = None,
        argv: Sequence[str] = (), backend: Backend | None = None,
        task_landings: int | None = None) -> dict[str, Any]:
    """Run the reproduction; returns the JSON-able result (also written to results.json).

    ``policies``: the rollouts section's policies (see
    :func:`~experiments.reproduce.rollouts.rollout_policies`; None for its default set);
    resolved before any section runs, so that a bad name fails at once. ``backend`` runs the
    maps' tasks (Figure 11's, of ``task_landings`` drops each, and the rollouts'; this process
    by default); the results do not depend on it.
    """
    if task_landings is not None and task_landings < 1:
        raise ValueError(f"--task-landings: must be at least 1; got {task_landings}")
    sections = list(SECTIONS if not sections else sections)
    unknown = [s for s in sections if s not in SECTIONS]
    if unknown:
        raise ValueError(f"unknown section(s) {', '.join(unknown)}; valid: {', '.join(SECTIONS)}")
    sections = [s for s in SECTIONS if s in sections]
    settings = Settings.coarse(seed) if quick else Settings.full(seed)
    pols, notes = rollouts.rollout_policies(policies) if "rollouts" in sections else ([], [])
    out = check_writable_folder(out, "--out")
    # the folder appears whole at the end: filled under a temporary name beside it, renamed
    # when every section and the report are done (an interrupted run leaves none)
    with atomic_folder(out) as tmp:
        t0 = time.perf_counter()
        with Progress(progress) as prog:
            ctx = Context(settings, tmp, prog, policies=pols, policy_notes=notes,
                          backend=backend or LocalBackend())
            if task_landings is not None:
                ctx.task_landings = int(task_landings)
            for name in sections:
                ts = time.perf_counter()
                SECTION_FUNCS[name](ctx)
                ctx.timings[name] = time.perf_counter() - ts
            if "table4" not in ctx.data and "table4" in ctx.cache:  # fitted for a figure
                ctx.data["table4"] = ([table4.json_row(r) for r in ctx.cache["table4"]["rows"]]
                                      + [table4.theoretical_row(reference(ctx))])
                ctx.data["table4_eq27"] = [table4.json_row(r)
                                           for r in ctx.cache["table4"]["eq27"]]
        wall = time.perf_counter() - t0
        write_report(ctx, sections, wall, argv)
        result = {
            "paper": "Seriani, A New Mechanism for Soft Landing in Robotic Space Exploration",
            "settings": {k: getattr(settings, k) for k in settings.__dataclass_fields__},
            "sections": sections, "wall_time_s": wall, "section_times_s": ctx.timings,
            **{k: v for k, v in ctx.data.items()},
            "comparisons": [c.row() for c in ctx.comparisons],
            "reproduced_within_2_percent": sum(c.reproduced for c in ctx.comparisons),
            "compared": sum(math.isfinite(c.deviation) for c in ctx.comparisons),
            "out": display_path(out), "files": sorted(set(ctx.files)) + ["results.json"],
        }
        result = json_safe(result)
        (tmp / "results.json").write_text(json.dumps(result, indent=1))
    return result
