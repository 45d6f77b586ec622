"""The oracle's damping schedule and deceleration against the best heuristic and the best agent.

    python -m experiments.oracle_figure [--out results] [--agents-dir agents/pretrained]

Three landings: the nominal drop (Table 2, H = 0.5 m), a light body (the Moon's gravity,
otherwise Table 2) and a heavy lander on stiff ground (the Table 5 upper ends: chassis mass
1.88 kg, ground stiffness 8000 N/m, Earth's gravity). For each, the oracle
(:mod:`vrd_gym.policies.oracle`, its optimised open-loop schedule, from the cache when there), the
heuristic controller of the same (VRD) leg with the best return on that landing, and the agent
of ``--agents-dir`` with the best return (one with the VRD leg if there is one, else the best of
the others, its leg named; none if there are no agents or stable-baselines3 is missing).

Top row: the hinge damping in force [N m s/rad] (passive part included) against the time since
touchdown, with the instant each policy engages the ratchet (dotted). Bottom row: the chassis
deceleration (the kinematic ``y''`` over each 1 ms step, up > 0: positive while it slows the
fall) with
the theoretical best ``v^2 / (2 Y)``. Writes ``oracle_schedules.png`` and
``oracle_figure.json`` (every policy's return and metrics on each landing) to ``--out``.
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import math
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from vrd_gym.atomic import atomic_path, atomic_write_text
from vrd_gym.envs import EnvConfig
from vrd_gym.jsonsafe import json_safe
from vrd_gym.params import GRAVITY_PRESETS, LanderParams
from vrd_gym.policies import (
    OraclePolicy,
    Policy,
    load_agent,
    make_policy,
    policy_names,
    rollout,
    shipped_agents,
)
from vrd_gym.policies.agent import DEFAULT_AGENTS_DIR

#: The landings of the figure: title, parameters.
SCENARIOS: tuple[tuple[str, LanderParams], ...] = (
    ("Nominal drop (Table 2, H = 0.5 m)", LanderParams()),
    ("Moon (g = 1.62 m/s², otherwise Table 2)",
     LanderParams(gravity_m_s2=GRAVITY_PRESETS["moon"])),
    ("Heavy lander, stiff ground (m = 1.88 kg, k_gd = 8000 N/m)",
     LanderParams(lander_mass_kg=1.88, ground_stiffness_N_per_m=8000.0)),
)


def landing(policy: Policy, params: LanderParams) -> dict[str, Any]:
    """One landing of ``policy`` on ``params`` (a :func:`~vrd_gym.policies.rollout`) with its
    per-step history: ``t`` [s since touchdown, at the end of each step], ``damping``
    [N m s/rad in force during the step], ``ratchet`` (0/1), ``decel`` [m/s^2, the chassis'
    y'' over the step: positive while it slows the fall]; and the last step's ``info``."""
    # the landing's parameters are the domain's base: a policy's own leg (its spring) applies
    run = rollout(policy, EnvConfig(params=params), record=True, parallel=False)
    if run.histories is None:  # record=True records them
        raise RuntimeError("the rollout recorded no time histories")
    n = int(run.lengths[0])
    h = {key: v[1: n + 1, 0] for key, v in run.histories.items()}  # the rows after each step
    return {"t": h["t"], "damping": h["damping"], "ratchet": h["ratchet"], "decel": h["acc"],
            "info": run.infos[0], "params": run.params[0]}


def _leg(policy: Policy) -> str:
    return str(policy.env_overrides.get("spring") or "vrd")


def best_of(policies: Sequence[Policy], params: LanderParams) -> tuple[Policy, dict] | None:
    """The policy with the best return on ``params`` (one of the VRD leg if there is one) and
    its landing."""
    if not policies:
        return None
    runs = [(pol, landing(pol, params)) for pol in policies]
    same = [r for r in runs if _leg(r[0]) == "vrd"] or runs
    return max(same, key=lambda r: r[1]["info"]["episode_return"])


def _agents(agents_dir: str | Path | None) -> list[Policy]:
    found = shipped_agents(agents_dir)
    if not found:
        print(f"no agents in {agents_dir}: the figure shows the oracle and the heuristics",
              file=sys.stderr)
        return []
    if importlib.util.find_spec("stable_baselines3") is None:
        print("stable-baselines3 is not installed: the agents are left out", file=sys.stderr)
        return []
    return [load_agent(path, name) for name, path in found.items()]


def main(argv: Sequence[str] | None = None, shown_out: Path | None = None) -> int:
    """The command; ``shown_out``: the folder to name in the last line instead of ``--out``
    (the demo fills a temporary folder that becomes its results folder)."""
    parser = argparse.ArgumentParser(prog="python -m experiments.oracle_figure",
                                     description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("results"), metavar="DIR")
    parser.add_argument("--agents-dir", default=str(DEFAULT_AGENTS_DIR), metavar="DIR",
                        help="where the trained agents are (default agents/pretrained)")
    args = parser.parse_args(argv)

    # matplotlib is an optional dependency (the plot extra)
    import matplotlib  # noqa: PLC0415

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # noqa: PLC0415

    heuristics = [h for h in (make_policy(n) for n in policy_names("heuristics"))
                  if _leg(h) == "vrd"]
    agents = _agents(args.agents_dir)
    oracle = OraclePolicy()
    fig, axes = plt.subplots(2, len(SCENARIOS), figsize=(5.2 * len(SCENARIOS), 7.5),
                             squeeze=False)
    summary: list[dict[str, Any]] = []
    styles = {"oracle": ("k", "-", 1.8), "heuristic": ("C0", "--", 1.2), "agent": ("C3", "-", 1.2)}
    for col, (title, params) in enumerate(SCENARIOS):
        shown: list[tuple[str, Policy, dict]] = [("oracle", oracle, landing(oracle, params))]
        for kind, group in (("heuristic", heuristics), ("agent", agents)):
            best = best_of(group, params)
            if best is not None:
                shown.append((kind, *best))
        t_end = max(float(run["info"]["deceleration_time"]) for *_, run in shown
                    if math.isfinite(run["info"]["deceleration_time"]))
        t_end = 1.4 * t_end + 0.01
        ax_c, ax_a = axes[0, col], axes[1, col]
        entry: dict[str, Any] = {"scenario": title, "params": params.to_dict(), "policies": []}
        for kind, pol, run in shown:
            colour, ls, lw = styles[kind]
            info = run["info"]
            leg = "" if _leg(pol) == "vrd" else f", {_leg(pol)} leg"
            label = f"{pol.name} ({kind}{leg}): return {info['episode_return']:.3f}"
            keep = run["t"] <= t_end
            t_ms = run["t"][keep] * 1e3
            ax_c.step(t_ms, run["damping"][keep], where="post", color=colour, ls=ls, lw=lw,
                      label=label)
            ax_a.plot(t_ms, run["decel"][keep], color=colour, ls=ls, lw=lw)
            on = np.flatnonzero(run["ratchet"] > 0.5)
            if on.size and run["t"][on[0]] <= t_end:
                for ax in (ax_c, ax_a):
                    ax.axvline(run["t"][on[0]] * 1e3, color=colour, ls=":", lw=0.9)
            entry["policies"].append({
                "policy": pol.name, "kind": kind, "leg": _leg(pol),
                "return": info["episode_return"], "peak_over_best": info["peak_over_best"],
                "rebound_over_stroke": info["rebound_over_stroke"],
                "bottomed_out": bool(info["bottomed_out"]), "crashed": bool(info["crashed"]),
                "ratchet_engaged_s": float(run["t"][on[0]]) if on.size else None,
            })
        best = params.best_possible_deceleration_m_s2
        ax_a.axhline(best, color="0.4", lw=1.0, label=f"theoretical best {best:.1f} m/s²")
        ax_c.set_title(title, fontsize=10)
        ax_c.set_ylabel("hinge damping in force [N m s/rad]")
        ax_a.set_ylabel("deceleration ÿ [m/s²] (mean over each 1 ms step)")
        ax_a.set_xlabel("time since touchdown [ms]")
        top = max(float(np.max(run["damping"])) for *_, run in shown)
        ax_c.set_ylim(0.0, 1.45 * top)  # room for the legend above the schedules
        ax_c.legend(fontsize=7, loc="upper left")
        ax_a.legend(fontsize=7, loc="upper right")
        for ax in (ax_c, ax_a):
            ax.grid(alpha=0.3)
            ax.set_xlim(0.0, t_end * 1e3)
        r = oracle.results[0]
        entry["oracle"] = {"base": r.base, "evaluations": r.evaluations,
                           "generations": r.generations, "history": r.history}
        summary.append(entry)
    fig.suptitle("The oracle (optimised open-loop schedule) against the best heuristic and "
                 "agent; dotted: ratchet engaged", fontsize=11)
    fig.tight_layout()
    args.out.mkdir(parents=True, exist_ok=True)
    png = args.out / "oracle_schedules.png"
    with atomic_path(png) as tmp:  # each file whole or not at all
        fig.savefig(tmp, dpi=120, format="png")
    plt.close(fig)
    atomic_write_text(args.out / "oracle_figure.json",
                      json.dumps(json_safe(summary), indent=1) + "\n")
    for entry in summary:
        print(entry["scenario"])
        for p in entry["policies"]:
            print(f"  {p['policy']:<24} {p['kind']:<9} return {p['return']:8.4f}  "
                  f"peak/best {p['peak_over_best']:6.3f}  rebound/stroke "
                  f"{p['rebound_over_stroke']:.3f}")
    shown = args.out if shown_out is None else Path(shown_out)
    print(f"wrote {shown / png.name} and {shown / 'oracle_figure.json'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
