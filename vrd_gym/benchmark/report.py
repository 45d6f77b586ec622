"""The benchmark's outputs: one table of results, rendered to CSV, Markdown (tabulate) and the
terminal (rich), the comparisons with their intervals, the generated statements, figures, JSON.

The table (:func:`table_rows`: one row per policy and group, the columns of :data:`COLUMNS`)
is the one every rendering shows; the comparisons (:func:`compare`) pair an agent with every
passive design and heuristic on the same landings, each with the paired bootstrap interval of
the difference of returns; the statements (:func:`headline_markdown`) are written from them, so
that "beats" appears only where the interval excludes zero. tabulate, rich and matplotlib are
optional dependencies (the ``report`` and ``plot`` extras), imported where a rendering needs
them.
"""

from __future__ import annotations

import csv
import json
import math
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..atomic import atomic_folder
from ..jsonsafe import json_safe
from .runner import Evaluation, Result
from .stats import CONFIDENCE, EPISODE_FIELDS, METRICS, paired_difference, verdict

__all__ = [
    "COLUMNS",
    "COMPARED",
    "against_best_heuristics",
    "compare",
    "comparison_statement",
    "friction_lock_note",
    "headline_markdown",
    "heuristics_markdown",
    "markdown_tables",
    "print_tables",
    "table_rows",
    "to_json",
    "write_csv",
    "write_report",
    "write_report_into",
]


# ======================================================================= the table ==
def _fmt(x: float | None, digits: int = 2, scale: float = 1.0) -> str:
    return "n/a" if x is None or not math.isfinite(x) else f"{x * scale:.{digits}f}"


def _signed(x: float | None, digits: int) -> str:
    return "n/a" if x is None or not math.isfinite(x) else f"{x:+.{digits}f}"


def _interval(lo: float, hi: float, digits: int, signed: bool = False) -> str:
    if not (math.isfinite(lo) and math.isfinite(hi)):
        return ""
    f = _signed if signed else _fmt
    return f" [{f(lo, digits)}, {f(hi, digits)}]"


def _score(r: Result) -> str:
    if not math.isfinite(r.normalised_score):
        return "n/a"
    lo, hi = r.normalised_score_ci
    if lo == hi:  # the leg's own passive design or oracle: 0 or 1 on every resample
        return _fmt(r.normalised_score, 2)
    return _fmt(r.normalised_score, 2) + _interval(lo, hi, 2)


#: The columns of a group's table: header, cell of a result.
COLUMNS: list[tuple[str, Callable[[Result], str]]] = [
    ("return", lambda r: f"{_fmt(r.metrics['return_mean'], 3)} ± "
                         f"{_fmt(r.metrics['return_std'], 2)}"),
    ("Δ oracle", lambda r: _signed(r.metrics["return_gap_to_oracle"], 3)),
    ("peak / best", lambda r: f"{_fmt(r.metrics['peak_over_best_mean'])} ± "
                              f"{_fmt(r.metrics['peak_over_best_std'])}"),
    ("η_E,eff", lambda r: f"{_fmt(r.metrics['eta_E_eff_mean'], 3)} ± "
                          f"{_fmt(r.metrics['eta_E_eff_std'], 2)}"),
    ("rebound [mm]", lambda r: f"{_fmt(r.metrics['rebound_height_mean'], 1, 1e3)} ± "
                               f"{_fmt(r.metrics['rebound_height_std'], 1, 1e3)}"),
    ("bottom-out", lambda r: f"{_fmt(r.metrics['bottom_out_rate'], 0, 100)} %"),
    ("settle [ms]", lambda r: f"{_fmt(r.metrics['settle_time_mean'], 0, 1e3)}"),
    ("settled", lambda r: f"{_fmt(r.metrics['settled_rate'], 0, 100)} %"),
    ("score [95 % CI]", _score),
]


def _best_return(rows: Sequence[Result]) -> float:
    """The best mean return of a table's rows, the oracles' aside (bounds, not contenders; their
    means are over fewer episodes)."""
    pool = [r for r in rows if r.kind != "oracle"] or list(rows)
    return max(r.metrics["return_mean"] for r in pool)


def table_rows(ev: Evaluation, group: str) -> list[dict[str, Any]]:
    """The table of one group: a row per policy (``policy``, ``kind``, ``best`` (the best mean
    return but the oracles'), and one formatted cell per column of :data:`COLUMNS`)."""
    rows = ev.group_results(group)
    if not rows:
        return []
    best = _best_return(rows)
    return [{"policy": r.policy, "kind": r.kind,
             "best": r.metrics["return_mean"] == best and r.kind != "oracle",
             **{head: cell(r) for head, cell in COLUMNS}} for r in rows]


def _table_title(ev: Evaluation, group: str) -> str:
    """A group table's title: the largest episode count, and how many the oracles ran if
    fewer."""
    rows = ev.group_results(group)
    title = next((g.title for g in ev.groups if g.name == group), group)
    n = max(r.n_episodes for r in rows)
    text = f"{title}: {n} episode{'s' if n != 1 else ''} per policy"
    fewer = [r.n_episodes for r in rows if r.kind == "oracle" and r.n_episodes < n]
    if fewer:
        text += f" (oracle: the first {fewer[0]}; Δ oracle and the score over those)"
    return text


def _markdown(headers: Sequence[str], rows: Sequence[Sequence[str]],
              align: Sequence[str]) -> list[str]:
    # tabulate is an optional dependency (the report extra)
    from tabulate import tabulate  # noqa: PLC0415

    text = tabulate([list(r) for r in rows], headers=list(headers), tablefmt="pipe",
                    colalign=tuple(align), disable_numparse=True)
    return text.splitlines()


def friction_lock_note(ev: Evaluation, group: str) -> str:
    """The note under a group's table when some of its landings locked by friction (the
    environment's ``friction_locked``), else "": how many, and why they are not a policy's
    failure."""
    counts = {(int(round(r.metrics["friction_locked_rate"] * r.n_episodes)), r.n_episodes)
              for r in ev.group_results(group)
              if math.isfinite(r.metrics.get("friction_locked_rate", math.nan))}
    counts = {c for c in counts if c[0] > 0}
    if not counts:
        return ""
    k, n = max(counts, key=lambda c: c[1])
    same = "for every policy" if len({c[0] / c[1] for c in counts}) == 1 else \
        "for the policy with the most episodes (the others: " + ", ".join(
            f"{a} of {b}" for a, b in sorted(counts) if (a, b) != (k, n)) + ")"
    return (f"Friction lock: {k} of {n} landings ({100.0 * k / n:.1f} %) of this group lock by "
            f"friction, {same}: their ground friction is above the foot's sticking ratio (at "
            "most cot|θ0| = 0.603 for Table 2's leg; docs/model.md §10), so the foot sticks and "
            "the leg cannot compress; no damping or ratchet command changes such a landing "
            "(the chassis bounces on the ground spring and rarely settles). Their rebound and "
            "settling are the model's, counted alike against every policy "
            "(`friction_locked_rate`; `friction_locked` in episodes.csv).")


def markdown_tables(ev: Evaluation) -> list[str]:
    """The tables of :func:`print_tables` in Markdown (the best mean return in bold), each
    with its friction-lock note (:func:`friction_lock_note`) where it has one."""
    lines: list[str] = []
    heads = ["policy", "kind", *(h for h, _ in COLUMNS)]
    align = ["left", "left", *(["right"] * len(COLUMNS))]
    for group in ev.groups:
        rows = table_rows(ev, group.name)
        if not rows:
            continue
        cells = [[f"**{r['policy']}**" if r["best"] else r["policy"], r["kind"],
                  *(r[h] for h, _ in COLUMNS)] for r in rows]
        lines += [f"### {_table_title(ev, group.name)}", "", *_markdown(heads, cells, align), ""]
        note = friction_lock_note(ev, group.name)
        if note:
            lines += [note, ""]
    return lines


# ================================================================== the comparisons ==
#: The metrics of a comparison's differences, and whether higher is better.
COMPARED: dict[str, bool] = {
    "return_mean": True,
    "peak_over_best_mean": False,
    "eta_E_eff_mean": True,
    "rebound_height_mean": False,
    "bottom_out_rate": False,
    "settle_time_mean": False,
}


def _paired_returns(a: Result, b: Result) -> tuple[np.ndarray, np.ndarray]:
    xs, ys = [], []
    for c in a.cases:
        other = next((d for d in b.cases if d.case == c.case), None)
        if other is None:
            continue
        k = min(c.n_episodes, other.n_episodes)
        xs.append(c.records["return"][:k])
        ys.append(other.records["return"][:k])
    if not xs:
        return np.zeros(0), np.zeros(0)
    return np.concatenate(xs), np.concatenate(ys)


def compare(ev: Evaluation, scenario: str | None = None,
            agent: str | None = None) -> dict[str, Any] | None:
    """An agent (by default the best: highest mean return on ``scenario``, the suite's headline
    group by default) against every passive baseline and heuristic, on the same landings.

    Returns ``{"scenario", "agent", "best", "beats_all", "counts", "agent_metrics", "rows"}``,
    each row ``{"policy", "kind", "difference", "ci_low", "ci_high", "n_pairs", "verdict",
    "delta"}``: the mean over the paired episodes of the agent's return minus the policy's, its
    paired bootstrap 95 % interval, ``"beats"`` / ``"level with"`` / ``"loses to"``
    (:func:`~vrd_gym.benchmark.stats.verdict`) and the differences of the other metrics' means
    (:data:`COMPARED`); None when no agent was evaluated on ``scenario``.
    """
    scenario = scenario or ev.suite.headline_group
    rows = ev.group_results(scenario)
    agents = [r for r in rows if r.kind == "agent" and (agent is None or r.policy == agent)]
    if not agents:
        return None
    best = max(agents, key=lambda r: r.metrics["return_mean"])
    others = [r for r in rows if r is not best and r.kind not in ("agent", "oracle")]
    table = []
    for r in others:
        mine, theirs = _paired_returns(best, r)
        diff, lo, hi = paired_difference(mine, theirs)
        table.append({"policy": r.policy, "kind": r.kind, "difference": diff, "ci_low": lo,
                      "ci_high": hi, "n_pairs": int(mine.size), "verdict": verdict(lo, hi),
                      "delta": {k: best.metrics[k] - r.metrics[k] for k in COMPARED}})
    counts = {v: sum(row["verdict"] == v for row in table)
              for v in ("beats", "level with", "loses to")}
    return {"scenario": scenario, "agent": best.policy, "best": agent is None,
            "beats_all": bool(table) and counts["beats"] == len(table), "counts": counts,
            "agent_metrics": {k: best.metrics[k] for k in COMPARED}, "rows": table}


def _names(rows: Sequence[Mapping[str, Any]]) -> str:
    parts = [f"`{r['policy']}` ({_signed(r['difference'], 3)} "
             f"[{_signed(r['ci_low'], 3)}, {_signed(r['ci_high'], 3)}])" for r in rows]
    return parts[0] if len(parts) == 1 else ", ".join(parts[:-1]) + " and " + parts[-1]


def comparison_statement(cmp: Mapping[str, Any]) -> str:
    """The comparison in words, generated from the intervals: "beats" where the paired 95 %
    interval of the difference of returns lies above zero, "level with" where it holds zero,
    "loses to" where it lies below."""
    rows = cmp["rows"]
    who = "the best agent" if cmp.get("best", True) else "the agent"
    m = cmp["agent_metrics"]
    n = max((r["n_pairs"] for r in rows), default=0)
    head = (f"On `{cmp['scenario']}` ({n} landings, the same for every policy), {who} "
            f"`{cmp['agent']}` (mean return {m['return_mean']:.3f})")
    by = {v: [r for r in rows if r["verdict"] == v] for v in ("beats", "level with",
                                                              "loses to")}
    total = len(rows)
    parts = []
    if by["beats"]:
        word = f"all {total}" if len(by["beats"]) == total else f"{len(by['beats'])} of the " \
            f"{total}"
        parts.append(f"beats {word} passive baselines and heuristics it is compared with")
    if by["level with"]:
        parts.append(f"is level with {_names(by['level with'])}")
    if by["loses to"]:
        parts.append(f"loses to {_names(by['loses to'])}")
    if not parts:
        return head + " has nothing to be compared with."
    body = parts[0] if len(parts) == 1 else ", ".join(parts[:-1]) + ", and " + parts[-1]
    pct = round(CONFIDENCE * 100)
    return (f"{head} {body} (difference of mean returns, agent minus policy, with its paired "
            f"bootstrap {pct} % interval over the same landings).")


def _comparison_markdown(cmp: Mapping[str, Any]) -> list[str]:
    heads = ["policy", "kind", "Δ return [95 % CI]", "verdict", "Δ peak/best", "Δ η_E,eff",
             "Δ rebound [mm]", "Δ bottom-out [pp]", "Δ settle [ms]"]
    align = ["left", "left", "right", "left", *(["right"] * 5)]
    cells = [[row["policy"], row["kind"], _delta_return(row), row["verdict"],
              *_delta_cells(row["delta"])] for row in cmp["rows"]]
    return [comparison_statement(cmp), "", *_markdown(heads, cells, align)]


def _delta_return(row: Mapping[str, Any]) -> str:
    return _signed(row["difference"], 3) + _interval(row["ci_low"], row["ci_high"], 3,
                                                     signed=True)


def _delta_cells(d: Mapping[str, float]) -> list[str]:
    return [f"{d['peak_over_best_mean']:+.3f}", _signed(d["eta_E_eff_mean"], 3),
            f"{d['rebound_height_mean'] * 1e3:+.1f}", f"{d['bottom_out_rate'] * 100:+.0f}",
            f"{d['settle_time_mean'] * 1e3:+.0f}"]


def _pair_verdict(n_pairs: int, diff: float, lo: float, hi: float) -> str:
    """The verdict of a paired difference; over one landing (a deterministic case, no
    sampling spread) the difference itself is exact, and its sign decides."""
    if n_pairs == 1 and math.isfinite(diff):
        return "beats" if diff > 0 else ("loses to" if diff < 0 else "level with")
    return verdict(lo, hi)


def against_best_heuristics(ev: Evaluation) -> list[dict[str, Any]]:
    """Every agent on every group against the best heuristic of its own leg on that group
    (the heuristic of the same leg with the highest mean return there), on the same landings.

    One row per agent and group: ``{"scenario", "agent", "leg", "heuristic", "difference",
    "ci_low", "ci_high", "n_pairs", "verdict", "score", "score_ci", "heuristic_score"}``: the
    mean over the paired landings of the agent's return minus the heuristic's with its paired
    bootstrap 95 % interval, the verdict (over a single landing, exact: the sign of the
    difference), and both normalised scores (NaN without the leg's oracle). ``heuristic`` is
    None where the group has no heuristic of the agent's leg.
    """
    rows: list[dict[str, Any]] = []
    for group in ev.groups:
        results = ev.group_results(group.name)
        for agent in (r for r in results if r.kind == "agent"):
            pool = [r for r in results if r.kind == "heuristic" and r.leg == agent.leg]
            row: dict[str, Any] = {
                "scenario": group.name, "agent": agent.policy, "leg": agent.leg,
                "heuristic": None, "difference": math.nan, "ci_low": math.nan,
                "ci_high": math.nan, "n_pairs": 0, "verdict": "", "score":
                agent.normalised_score, "score_ci": tuple(agent.normalised_score_ci),
                "heuristic_score": math.nan}
            if pool:
                best = max(pool, key=lambda r: r.metrics["return_mean"])
                mine, theirs = _paired_returns(agent, best)
                diff, lo, hi = paired_difference(mine, theirs)
                row.update(heuristic=best.policy, difference=diff, ci_low=lo, ci_high=hi,
                           n_pairs=int(mine.size),
                           verdict=_pair_verdict(int(mine.size), diff, lo, hi),
                           heuristic_score=best.normalised_score)
            rows.append(row)
    return rows


def heuristics_markdown(ev: Evaluation) -> list[str]:
    """:func:`against_best_heuristics` as a Markdown table (empty without agents)."""
    rows = against_best_heuristics(ev)
    if not rows:
        return []
    heads = ["group", "agent", "leg", "best heuristic of the leg", "Δ return [95 % CI]",
             "verdict", "landings", "agent's score [95 % CI]", "heuristic's score"]
    align = ["left", "left", "left", "left", "right", "left", "right", "right", "right"]
    cells = []
    for r in rows:
        lo, hi = r["score_ci"]
        score = "n/a" if not math.isfinite(r["score"]) else (
            _fmt(r["score"], 2) + ("" if lo == hi else _interval(lo, hi, 2)))
        cells.append([r["scenario"], r["agent"], r["leg"], r["heuristic"] or "none",
                      _delta_return(r) if r["heuristic"] else "n/a", r["verdict"] or "n/a",
                      str(r["n_pairs"]), score, _fmt(r["heuristic_score"], 2)])
    pct = round(CONFIDENCE * 100)
    return [f"Each agent against the best heuristic of its own leg in each group (the "
            f"heuristic of that leg with the highest mean return there), on the same landings: "
            f"the difference of mean returns, agent minus heuristic, with its paired bootstrap "
            f"{pct} % interval (over one landing the difference is exact and its sign gives the "
            f"verdict), and the normalised scores (0: the leg's passive design, 1: its oracle).",
            "", *_markdown(heads, cells, align), ""]


def _agents_compared(ev: Evaluation, scenario: str) -> list[str]:
    return list(dict.fromkeys(r.policy for r in ev.group_results(scenario)
                              if r.kind == "agent"))


def _score_statement(ev: Evaluation, scenario: str) -> str | None:
    rows = [r for r in ev.group_results(scenario) if r.kind in ("heuristic", "agent")]
    scored = [r for r in rows if math.isfinite(r.normalised_score)]
    if not scored:
        return None
    n = max(r.normalised_episodes for r in scored)
    best = max(scored, key=lambda r: r.normalised_score)
    missing = sorted({r.leg for r in ev.group_results(scenario)
                      if not math.isfinite(r.normalised_score) and r.leg})
    text = (f"Normalised scores on `{scenario}` (0: the passive design of the policy's own leg, "
            f"1: the oracle of that leg, on the same {n} landings, with paired bootstrap "
            f"95 % intervals): the highest is `{best.policy}`'s, {_score(best)}")
    others = sorted((r for r in scored if r is not best), key=lambda r: -r.normalised_score)
    if others:
        text += "; then " + ", ".join(f"`{r.policy}` {_score(r)}" for r in others[:4])
    text += "."
    if missing:
        text += (" Legs without an oracle in this run have no score (n/a): "
                 + ", ".join(f"`{leg}`" for leg in missing) + ".")
    return text


def headroom(ev: Evaluation, scenario: str) -> dict[str, Any] | None:
    """The headroom a learner has on ``scenario``: the best heuristic (highest mean return
    there) against the suite's reference oracle on the landings both ran (the oracle's: the
    first ones), ``{"scenario", "heuristic", "oracle", "gap", "ci_low", "ci_high", "n_pairs",
    "verdict"}``: the mean of the oracle's return minus the heuristic's with its paired
    bootstrap 95 % interval; None without a heuristic or the oracle there."""
    rows = ev.group_results(scenario)
    heuristics = [r for r in rows if r.kind == "heuristic"]
    oracle = next((r for r in rows if r.policy == ev.suite.reference_oracle), None)
    if not heuristics or oracle is None:
        return None
    best = max(heuristics, key=lambda r: r.metrics["return_mean"])
    mine, theirs = _paired_returns(oracle, best)
    if mine.size == 0:
        return None
    gap, lo, hi = paired_difference(mine, theirs)
    return {"scenario": scenario, "heuristic": best.policy, "oracle": oracle.policy,
            "gap": gap, "ci_low": lo, "ci_high": hi, "n_pairs": int(mine.size),
            "verdict": verdict(lo, hi)}


def headroom_statement(h: Mapping[str, Any]) -> str:
    """The headroom in words, generated from its interval."""
    pct = round(CONFIDENCE * 100)
    word = {"beats": "beats", "level with": "is level with", "loses to": "loses to"}[
        h["verdict"]]
    return (f"Headroom on `{h['scenario']}` ({h['n_pairs']} landings): the oracle "
            f"`{h['oracle']}` {word} the best heuristic `{h['heuristic']}` by "
            f"{_signed(h['gap'], 3)} [{_signed(h['ci_low'], 3)}, {_signed(h['ci_high'], 3)}] "
            f"in mean return (oracle minus heuristic, paired bootstrap {pct} % interval over "
            "the same landings).")


def headrooms(ev: Evaluation) -> list[dict[str, Any]]:
    """:func:`headroom` of each of the suite's headroom groups that ran."""
    out = [headroom(ev, g) for g in ev.suite.headroom_groups
           if any(x.name == g for x in ev.groups)]
    return [h for h in out if h is not None]


def headline_markdown(ev: Evaluation) -> list[str]:
    """The generated statements of the headline group: the best agent against every passive
    design and heuristic (then every other agent), and the normalised scores; empty without
    agents and scores."""
    scenario = ev.suite.headline_group
    lines: list[str] = []
    cmp = compare(ev, scenario)
    if cmp is not None:
        lines += ["**" + comparison_statement(cmp) + "**", ""]
        for name in _agents_compared(ev, scenario):
            if name != cmp["agent"]:
                other = compare(ev, scenario, name)
                if other is not None:
                    lines += [comparison_statement(other), ""]
    score = _score_statement(ev, scenario)
    if score is not None:
        lines += [score, ""]
    for h in headrooms(ev):
        lines += [headroom_statement(h), ""]
    return lines


# ========================================================================== outputs ==
def print_tables(ev: Evaluation, console: Any = None) -> None:
    """One rich table per scenario group, then the comparison of the best agent."""
    # rich is an optional dependency (the plot and report extras)
    from rich.console import Console  # noqa: PLC0415
    from rich.markup import escape  # noqa: PLC0415
    from rich.table import Table  # noqa: PLC0415

    console = console or Console(width=200)
    for group in ev.groups:
        rows = table_rows(ev, group.name)
        if not rows:
            continue
        table = Table(title=escape(_table_title(ev, group.name)), title_justify="left")
        table.add_column("policy", justify="left", no_wrap=True)
        table.add_column("kind", justify="left")
        for head, _ in COLUMNS:
            table.add_column(escape(head), justify="right", no_wrap=True)
        for r in rows:
            table.add_row(r["policy"], r["kind"], *(escape(r[h]) for h, _ in COLUMNS),
                          style="bold" if r["best"] else None)
        note = friction_lock_note(ev, group.name)
        if note:
            table.caption = escape(note)
            table.caption_justify = "left"
        console.print(table)
    cmp = compare(ev)
    if cmp is not None:
        table = Table(title=escape(comparison_statement(cmp)), title_justify="left")
        heads = ["policy", "kind", "Δ return [95 % CI]", "verdict", "Δ peak / best",
                 "Δ η_E,eff", "Δ rebound [mm]", "Δ bottom-out [pp]", "Δ settle [ms]"]
        for k, head in enumerate(heads):
            table.add_column(escape(head), justify="left" if k in (0, 1, 3) else "right",
                             no_wrap=True)
        for row in cmp["rows"]:
            table.add_row(row["policy"], row["kind"], escape(_delta_return(row)),
                          row["verdict"], *_delta_cells(row["delta"]))
        console.print(table)
    rows = against_best_heuristics(ev)
    if rows:
        table = Table(title="Each agent against the best heuristic of its leg, per group "
                            "(paired 95 % intervals; one landing: exact)", title_justify="left")
        for k, head in enumerate(["group", "agent", "best heuristic of the leg",
                                  "Δ return [95 % CI]", "verdict", "landings",
                                  "agent's score", "heuristic's score"]):
            table.add_column(escape(head), justify="left" if k in (0, 1, 2, 4) else "right",
                             no_wrap=True)
        for r in rows:
            lo, hi = r["score_ci"]
            score = "n/a" if not math.isfinite(r["score"]) else (
                _fmt(r["score"], 2) + ("" if lo == hi else _interval(lo, hi, 2)))
            table.add_row(r["scenario"], r["agent"], r["heuristic"] or "none",
                          escape(_delta_return(r)) if r["heuristic"] else "n/a",
                          r["verdict"] or "n/a", str(r["n_pairs"]), escape(score),
                          _fmt(r["heuristic_score"], 2))
        console.print(table)
    for h in headrooms(ev):
        console.print(escape(headroom_statement(h)))


def _plain(obj: Any) -> Any:
    if isinstance(obj, Mapping):
        return {k: _plain(v) for k, v in obj.items()}
    return list(obj) if isinstance(obj, tuple) else obj


def to_json(ev: Evaluation) -> dict[str, Any]:
    """The evaluation as one JSON-ready object: ``{"results": [...], "suite": ...,
    "comparison": ..., "comparisons": [...], ...}``; every result carries its
    ``normalised_score`` (with ``normalised_score_ci_low`` and ``_high``), every comparison row
    its ``difference``, ``ci_low``, ``ci_high`` and ``verdict``."""
    suite = {g.name: {"title": g.title, "cases": [
        {"case": s.name, "env_kwargs": _plain(s.env_kwargs), "seed": s.seed,
         "randomised": s.randomised} for s in g.scenarios]} for g in ev.groups}
    scenario = ev.suite.headline_group
    return json_safe({
        "results": [r.to_dict() for r in ev.results],
        "suite": suite,
        "env_id": ev.suite.env_id,
        "episodes": ev.episodes,
        "comparison": compare(ev),
        "comparisons": [compare(ev, scenario, name) for name in _agents_compared(ev, scenario)],
        "statements": headline_markdown(ev),
        "headroom": headrooms(ev),
        "against_best_heuristics": against_best_heuristics(ev),
        "wall_time_s": round(ev.wall_time_s, 2),
    })


def write_csv(ev: Evaluation, out: Path) -> list[Path]:
    """``results.csv`` (policy x group, with the normalised score), ``cases.csv`` (policy x
    case) and ``episodes.csv`` (every episode's records: the tidy table the others summarise)."""
    keys = list(METRICS)
    p1, p2, p3 = out / "results.csv", out / "cases.csv", out / "episodes.csv"
    with open(p1, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["policy", "kind", "scenario", "n_episodes", *keys, "leg",
                    "normalised_score", "normalised_score_ci_low", "normalised_score_ci_high"])
        for r in ev.results:
            w.writerow([r.policy, r.kind, r.scenario, r.n_episodes,
                        *(r.metrics[k] for k in keys), r.leg, r.normalised_score,
                        *r.normalised_score_ci])
    with open(p2, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["policy", "kind", "scenario", "case", "n_episodes", *keys])
        for r in ev.results:
            for c in r.cases:
                w.writerow([r.policy, r.kind, r.scenario, c.case, c.n_episodes,
                            *(c.metrics[k] for k in keys)])
    with open(p3, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["policy", "kind", "scenario", "case", "episode", *EPISODE_FIELDS])
        for r in ev.results:
            for c in r.cases:
                for i in range(c.n_episodes):
                    w.writerow([r.policy, r.kind, r.scenario, c.case, i,
                                *(c.records[k][i] for k in EPISODE_FIELDS)])
    return [p1, p2, p3]


# ========================================================================== figures ==
def _plt() -> Any:
    # matplotlib is an optional dependency (the plot extra)
    import matplotlib  # noqa: PLC0415

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # noqa: PLC0415

    return plt


_KIND_COLOURS = {"passive": "0.6", "heuristic": "C0", "agent": "C3", "oracle": "black"}
_BAR_METRICS = [
    ("return_mean", "return_std", "return (higher is better)", 1.0),
    ("peak_over_best_mean", "peak_over_best_std", "peak deceleration / best possible", 1.0),
    ("eta_E_eff_mean", "eta_E_eff_std", "η_E,eff", 1.0),
    ("rebound_height_mean", "rebound_height_std", "rebound height [mm]", 1e3),
    ("bottom_out_rate", None, "bottom-out rate [%]", 100.0),
    ("settle_time_mean", "settle_time_std", "settling time [ms]", 1e3),
]


def plot_bars(ev: Evaluation, group: str, path: Path) -> Path | None:
    """Bar charts of the metrics per policy on one group (error bars: one standard deviation
    over the group's episodes)."""
    rows = ev.group_results(group)
    if not rows:
        return None
    plt = _plt()
    fig, axes = plt.subplots(2, 3, figsize=(14, 7.5))
    names = [r.policy for r in rows]
    colours = [_KIND_COLOURS.get(r.kind, "C1") for r in rows]
    y = np.arange(len(rows))
    for ax, (key, std, label, scale) in zip(axes.flat, _BAR_METRICS, strict=True):
        vals = np.array([r.metrics[key] for r in rows], dtype=float) * scale
        err = (np.array([r.metrics[std] for r in rows], dtype=float) * scale) if std else None
        ax.barh(y, np.nan_to_num(vals), xerr=err, color=colours, alpha=0.9,
                error_kw={"lw": 0.8, "alpha": 0.6})
        ax.set_yticks(y)
        ax.set_yticklabels(names if ax in axes[:, 0] else [""] * len(names), fontsize=8)
        ax.invert_yaxis()
        ax.set_title(label, fontsize=10)
        ax.grid(axis="x", alpha=0.3)
    title = next((g.title for g in ev.groups if g.name == group), group)
    legend = "grey passive, blue heuristic, red agent" + (
        ", black oracle" if any(r.kind == "oracle" for r in rows) else "")
    fig.suptitle(f"{title}: {legend}")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _colours(plt: Any, kinds: Sequence[str]) -> list[Any]:
    """Greys and blues for the passive designs, warm colours for the heuristics, strong
    distinct colours for the agents, so that each kind reads as a family."""
    palettes = {
        "passive": [plt.get_cmap("Blues")(0.35 + 0.6 * i / 9) for i in range(10)],
        "heuristic": [plt.get_cmap("tab10")(i) for i in (1, 2, 4, 5, 6, 8, 9)],
        "agent": ["crimson", "darkgreen", "darkviolet", "darkgoldenrod", "teal"],
        "oracle": ["black", "dimgrey"],
    }
    used = {k: 0 for k in palettes}
    out = []
    for kind in kinds:
        pal = palettes.get(kind, palettes["heuristic"])
        out.append(pal[used.get(kind, 0) % len(pal)])
        used[kind] = used.get(kind, 0) + 1
    return out


def plot_nominal_histories(ev: Evaluation, path: Path) -> Path | None:
    """ÿ_G and the leg angle against time for every policy on the nominal drop, with the
    theoretical best (the constant deceleration that stops the drop in the full stroke)."""
    if not ev.histories:
        return None
    plt = _plt()
    fig, (ax1, ax2) = plt.subplots(2, 1, sharex=True, figsize=(11, 9))
    kinds = {r.policy: r.kind for r in ev.results}
    styles = {"passive": ":", "heuristic": "--", "agent": "-", "oracle": "-."}
    colours = _colours(plt, [kinds.get(name, "") for name in ev.histories])
    for k, (name, h) in enumerate(ev.histories.items()):
        t = h["t"]
        keep = np.isfinite(t) & (t <= 0.3)
        kind = kinds.get(name, "")
        lw = {"agent": 2.0, "heuristic": 1.4, "oracle": 2.0}.get(kind, 0.9)
        colour = colours[k]
        ax1.plot(t[keep] * 1e3, h["acc"][keep], ls=styles.get(kind, "-"), lw=lw, color=colour,
                 label=f"{name} ({kind})")
        ax2.plot(t[keep] * 1e3, np.degrees(h["theta"][keep]), ls=styles.get(kind, "-"), lw=lw,
                 color=colour)
    best = ev.best_possible.get("nominal")
    if best is not None:
        ax1.axhline(best, color="k", lw=1.4,
                    label=f"theoretical best v²/(2 Y), full stroke: {best:.1f} m/s²")
    ax1.set_ylabel(r"$\ddot y_G$ [m/s$^2$] (mean over each 1 ms step)")
    ax2.set_ylabel("leg angle θ [deg]")
    ax2.set_xlabel("time since touchdown [ms]")
    ax1.legend(fontsize=7, ncol=3)
    for ax in (ax1, ax2):
        ax.grid(alpha=0.3)
    fig.suptitle("Nominal drop (Table 2, H = 0.5 m): every policy (dotted passive, dashed "
                 "heuristic, solid agent, dash-dotted oracle)")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def plot_drop_sweep(ev: Evaluation, path: Path) -> Path | None:
    """Return and peak/best against the drop height, one line per policy."""
    rows = ev.group_results("drop-height")
    if not rows:
        return None
    group = next(g for g in ev.groups if g.name == "drop-height")
    heights = {s.name: float(s.config.kwargs["drop_height"]) for s in group.scenarios}
    plt = _plt()
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(12, 4.5))
    styles = {"passive": ":", "heuristic": "--", "agent": "-", "oracle": "-."}
    colours = _colours(plt, [r.kind for r in rows])
    for k, r in enumerate(rows):
        h = [heights[c.case] for c in r.cases]
        kw = {"ls": styles.get(r.kind, "-"), "marker": "o", "ms": 3, "color": colours[k],
              "lw": {"agent": 2.0, "heuristic": 1.4, "oracle": 2.0}.get(r.kind, 0.9)}
        ax1.plot(h, [c.metrics["return_mean"] for c in r.cases], label=r.policy, **kw)
        ax2.plot(h, [c.metrics["peak_over_best_mean"] for c in r.cases], **kw)
    ax1.set_ylabel("return")
    ax2.set_ylabel("peak deceleration / best possible")
    for ax in (ax1, ax2):
        ax.set_xlabel("drop height H [m]")
        ax.grid(alpha=0.3)
    ax1.legend(fontsize=7, ncol=2)
    fig.suptitle("Drop-height sweep (nominal design)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


# =========================================================================== report ==
def _return_formula(ev: Evaluation) -> str:
    """The return and the settling-time convention in words, from the scenarios' own
    configurations (their weights and time limit)."""
    configs = [s.config for g in ev.groups for s in g.scenarios]
    weights = {tuple(c.weights.items()) for c in configs}
    limits = {c.time_limit_s for c in configs}
    if len(weights) == 1:
        w = dict(next(iter(weights)))
        terms = [(w["w_peak"], "peak/best"), (w["w_rebound"], "rebound/stroke"),
                 (w["w_bottom"], "bottomed out")]
        terms += [(w["w_crash"], "crashed")] if "w_crash" in w else \
            [(w["w_slide"], "slide/leg length"), (w["w_fail"], "failed")]
        formula = "minus (" + " + ".join(
            name if wk == 1.0 else f"{wk:g} {name}" for wk, name in terms if wk != 0.0) + ")"
    else:
        formula = "minus the weighted metrics (each scenario's weights)"
    limit = (f"the {next(iter(limits)):g} s limit" if len(limits) == 1
             else "its scenario's time limit")
    return (f"Return: {formula}; peak/best: the peak deceleration over the drop's best possible "
            f"deceleration v²/(2 Y_available); settle: time from touchdown to settling (an "
            f"episode that does not settle counts as {limit})")


def write_report(ev: Evaluation, out: str | Path, command: str = "vrd-gym evaluate") -> Path:
    """CSV files, figures, ``results.json`` and ``REPORT.md`` as the folder ``out``; returns
    the report's path. The folder is written whole or not at all: filled under a temporary
    name beside it and renamed at the end (a folder already there is replaced), so that an
    interrupted run leaves ``out`` as it was (:func:`vrd_gym.atomic.atomic_folder`)."""
    out = Path(out)
    with atomic_folder(out) as tmp:
        write_report_into(ev, tmp, command)
    return out / "REPORT.md"


def write_report_into(ev: Evaluation, out: str | Path,
                      command: str = "vrd-gym evaluate") -> Path:
    """:func:`write_report`'s files into the existing folder ``out`` as they are made (a
    caller that adds files of its own fills a folder of :func:`vrd_gym.atomic.atomic_folder`
    with it); returns the report."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    write_csv(ev, out)
    (out / "results.json").write_text(json.dumps(to_json(ev), indent=1, allow_nan=False) + "\n")
    figures: list[tuple[str, Path | None]] = []
    figures.append(("Nominal drop, every policy", plot_nominal_histories(
        ev, out / "nominal_time_histories.png")))
    for g in ev.groups:
        figures.append((f"{g.title}: metrics per policy",
                        plot_bars(ev, g.name, out / f"bars_{g.name}.png")))
    figures.append(("Drop-height sweep", plot_drop_sweep(ev, out / "drop_height_sweep.png")))
    pct = round(CONFIDENCE * 100)
    lines = ["# Evaluation benchmark", "",
             f"Produced by `{command}` in {ev.wall_time_s:.0f} s. Randomised groups: "
             f"{ev.episodes} episodes per policy; deterministic cases run once. "
             f"{_return_formula(ev)}; Δ oracle: the return minus the reference oracle's "
             f"(`{ev.suite.reference_oracle}`) on the same episodes (those both ran; n/a "
             "without the oracle); score: the normalised score, 0 for the passive design of "
             "the policy's own leg and 1 for the oracle of that leg on the same landings (n/a "
             f"where that oracle did not run), with its paired bootstrap {pct} % interval; "
             "± one standard deviation over the group's episodes. A policy \"beats\" another "
             f"only where the paired bootstrap {pct} % interval of the difference of returns "
             "over the same landings excludes zero; where it holds zero the two are \"level "
             "with\" each other.", ""]
    headline = headline_markdown(ev)
    cmp = compare(ev)
    if headline:
        lines += ["## Headline", ""] + headline
    if cmp is not None:
        lines += ["## The best agent against every other policy", ""]
        lines += _comparison_markdown(cmp) + [""]
        for name in _agents_compared(ev, cmp["scenario"]):
            if name != cmp["agent"]:
                other = compare(ev, cmp["scenario"], name)
                if other is not None:
                    lines += [f"### {name} against the baselines and heuristics", ""]
                    lines += _comparison_markdown(other) + [""]
    against = heuristics_markdown(ev)
    if against:
        lines += ["## Each agent against the best heuristic of its leg, per group", ""]
        lines += against
    lines += ["## Tables", ""] + markdown_tables(ev)
    notes = sorted({f"`{r.leg}`: {r.normalised_note}" for r in ev.results
                    if r.normalised_note and r.leg})
    if notes:
        lines += ["Scores marked n/a: " + "; ".join(notes) + ".", ""]
    lines += ["## Policies", "", *_markdown(
        ["policy", "kind", "leg", "description"],
        [[r.policy, r.kind, r.leg, r.description] for r in
         {r.policy: r for r in ev.results}.values()], ["left"] * 4)]
    lines += ["", "## Suite", ""]
    for g in ev.groups:
        cases = ", ".join(f"{s.name} (seed {s.seed}" + (", randomised)" if s.randomised
                                                        else ")") for s in g.scenarios)
        lines.append(f"* `{g.name}`: {g.title}: {cases}")
    lines += ["", "## Figures", ""]
    for title, path in figures:
        if path is not None:
            lines.append(f"![{title}]({path.name})")
    lines += ["", "Per-case numbers: `cases.csv`; every episode: `episodes.csv`; everything: "
              "`results.json`.", ""]
    report = out / "REPORT.md"
    report.write_text("\n".join(lines))
    return report
