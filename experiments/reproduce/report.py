"""REPORT.md: every section's Markdown between the reading of the paper and the closing list of
which numbers reproduce."""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

from .context import Context
from .markdown import md_table, num, pct

__all__ = ["closing", "display_argv", "display_path", "interpretation", "write_report"]


def interpretation(ctx: Context) -> str:
    """How the paper is read (the opening section of the report)."""
    ref = ctx.cache.get("reference")
    extra = ""
    if ref is not None:
        extra = (f" Here H* = {num(ref['H_star'], 7)} m and E_d* = {num(ref['E_d_star'], 7)} J "
                 f"(Y_d* = {num(ref['Y_d_star'])} m).")
    return "\n".join([
        "## How the paper is read",
        "",
        "- **One-third model.** One leg carries m/3 of the chassis (Sec 3.2); `lander_mass_kg` is "
        "the whole chassis m.",
        "- **The VRD reference (E_d*, Y_d*) of Eq 36.** The synthesised Table 2 drum (`vrd`), "
        "damped, at the drop height H* for which its chassis travels exactly the design stroke "
        "Y_d* = 0.13 m from touchdown to the inversion point; E_d* is its Eq 28. At Table 2's own "
        "H = 0.5 m the drum, synthesised for the chassis' touchdown kinetic energy alone, bottoms "
        "out in this model, and Table 4 itself fits D for every row, the VRD included." + extra,
        "- **Eqs 35-36.** Every other row fits (λ₁, H) so that Y_d = Y_d* and E_d = E_d*, with "
        "scipy's root finder (least squares as fallback); fit error = max(ε_Y, ε_E) at the "
        "solution. λ₁ is k_p (linear, preloaded with M_0 = 1 N m), M_0 (zero stiffness, Eq 27 "
        "VRD) or, for the synthesised drum, its design foot force F_c (the drum torque scales "
        "with it; reported as the drum's M_0, its torque at touchdown). λ₂ is reported as the "
        "effective drop D = H + Y_d.",
        "- **Undamped rows** fit to the same E_d*, Y_d* (one reference for the whole table); ε of "
        "an undamped row is against the undamped VRD row, as the paper prints it.",
        "- **Leg-mass rows**: m_l = 0.5, 0.2, 0.1 m_l,ref with the per-leg total m/3 + m_l held "
        "at the reference's.",
        "- **ÿ_G,max** is the largest kinematic deceleration of the chassis from touchdown to the "
        "inversion point; the theoretical best (Eq 30) is v²/(2Y_d); η_E,eff = theoretical best / "
        "ÿ_G,max.",
        "- **Figure 11 'compenetration'**: the paper's springs have no end stop, so a leg driven "
        "past its stroke turns on until the chassis meets the ground; the model's end stop "
        "catches it first. Not feasible (set to zero, as the paper does) is therefore a leg past "
        "its full stroke (`bottomed_out`) or the chassis reaching the ground (`crashed`).",
        "- Values the paper does not give take the model's defaults (leg mass at mid-length, "
        "slender-rod inertia, preload sharpness f, friction tolerance, u = 0); their effect on "
        "the reference is in the sensitivity table of Table 4.",
        "",
    ])


def closing(ctx: Context) -> str:
    """Which numbers reproduce, and the reasons named for those that do not."""
    ok = [c for c in ctx.comparisons if c.reproduced]
    bad = [c for c in ctx.comparisons if not c.reproduced and math.isfinite(c.deviation)]
    lines = ["## Which numbers reproduce", "",
             f"{len(ok)} of {len(ok) + len(bad)} compared numbers are within 2 % of the paper.", ""]
    if ok:
        lines += ["Within 2 %:", "",
                  md_table(["where", "quantity", "paper", "model", "deviation"],
                            [[c.where, c.quantity, num(c.paper, 6), num(c.model, 6),
                              pct(c.deviation)] for c in ok]), ""]
    if bad:
        cats: dict[str, int] = {}
        for c in bad:
            for cat in c.reason_category.split("; "):
                cats[cat] = cats.get(cat, 0) + 1
        lines += ["Not within 2 % (the reasons are given in each section above):", "",
                  md_table(["where", "quantity", "paper", "model", "deviation", "reason"],
                            [[c.where, c.quantity, num(c.paper, 6), num(c.model, 6),
                              pct(c.deviation), c.reason_category] for c in bad]), "",
                  "Numbers naming each reason (a number may name two): "
                  + "; ".join(f"{k}: {v}" for k, v in sorted(cats.items())) + ".", ""]
    return "\n".join(lines)


def display_path(path: str | Path) -> str:
    """A path as the report shows it: relative to the working directory, never absolute."""
    p = Path(path)
    if not p.is_absolute():
        return str(p)
    try:
        return str(p.resolve().relative_to(Path.cwd().resolve()))
    except ValueError:
        return p.name or "DIR"


def display_argv(argv: Sequence[str]) -> list[str]:
    out, path_next = [], False
    for a in argv:
        if path_next:
            out.append(display_path(a))
            path_next = False
            continue
        if a in ("--out", "--sample-figures"):
            path_next = True
        elif a.startswith(("--out=", "--sample-figures=")):
            k, _, v = a.partition("=")
            a = f"{k}={display_path(v)}"
        out.append(a)
    return out


def write_report(ctx: Context, sections: Sequence[str], wall_s: float, argv: Sequence[str]) -> None:
    """REPORT.md: the header, how the paper is read, every section run (in ``sections``' order)
    and the closing list."""
    s = ctx.settings
    head = [
        "# Reproduction of the paper's physics results",
        "",
        "Seriani, \"A New Mechanism for Soft Landing in Robotic Space Exploration\": the model's "
        "numbers beside the paper's. Generated by `python -m experiments.reproduce"
        + (" " + " ".join(display_argv(argv)) if argv else "")
        + "`; every number of the model below is computed by that run, every number of the "
        "paper comes from `experiments/paper_values.py`.",
        "",
        f"Run: {'quick (coarse)' if s.quick else 'full'}; integrator step {s.sim_dt:g} s "
        "(halved for a landing whose stiffest vibration needs a finer one, "
        "`vrd_gym.simulation.resolving_sim_dt`); "
        f"sections: {', '.join(sections)}; wall time {wall_s:.1f} s. Deviation = (model - "
        "paper) / |paper|; a number reproduces when |deviation| ≤ 2 %.",
        "",
    ]
    body = [ctx.report[k] for k in sections if k in ctx.report]
    text = ("\n".join(head) + "\n" + interpretation(ctx) + "\n" + "\n".join(body) + "\n"
            + closing(ctx))
    (ctx.out / "REPORT.md").write_text(text)
    ctx.files.append("REPORT.md")
