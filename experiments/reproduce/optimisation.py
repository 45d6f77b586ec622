"""The design optimisation of Eqs 31-33: scipy's differential evolution (seeded) maximising
eta_E over (r, r_1, m, w, s, Y_d), each candidate synthesised as in Sec 3.1.

Eq 32 depends on the lander mass alone, so the section shows what the optimisation can and
cannot recover of Table 2's optimised values.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from typing import Any

from scipy import optimize

from vrd_gym.params import LanderParams
from vrd_gym.physics.synthesis import synthesize

from .. import paper_values as PV
from . import style
from .context import BASE, REASON_PAPER, REASON_UNSTATED, Comparison, Context
from .markdown import md_table, num, pct

__all__ = ["OPT_BOUNDS", "compute", "describe", "plot", "section"]


OPT_BOUNDS: dict[str, tuple[float, float, str]] = {
    "r": (0.02, 0.10, "leg_pulley_radius_m"),
    "r1": (0.001, 0.010, "spring_pulley_radius_m"),
    "m": (0.45, 1.35, "lander_mass_kg"),
    "w": (0.01, 0.05, "drum_centre_distance_m"),
    "s": (0.15, 0.40, "leg_length_m"),
    "Y_d": (0.05, 0.20, "stroke_m"),
}


def _design_params(x: Sequence[float]) -> LanderParams:
    """A candidate of Eq 31; the drum is synthesised for F_c = E_d / Y_d, E_d = (m/3) g H."""
    kw = {OPT_BOUNDS[n][2]: float(v) for n, v in zip(OPT_BOUNDS, x, strict=True)}
    m = kw["lander_mass_kg"]
    kw["design_foot_force_N"] = (m / 3.0) * BASE.gravity_m_s2 * BASE.drop_height_m / kw["stroke_m"]
    return BASE.replace(**kw)


def _objective(x: Sequence[float]) -> float:
    """1/eta_E (Eq 32), with a penalty above 10 for designs that cannot be built."""
    try:
        p = _design_params(x)
        d = synthesize(p)
    except ValueError as exc:
        msg = str(exc)
        if "cannot store" in msg:
            e = BASE.spring_max_force_N**2 / (2 * BASE.spring_stiffness_N_per_m)
            m = float(x[2])
            need = (m / 3.0) * BASE.gravity_m_s2 * BASE.drop_height_m
            return 10.0 + 10.0 * max(need / e - 1.0, 0.0)
        return 20.0
    if not d.feasible:
        return 10.0 + max(-d.min_centre_distance_margin_m, 0.0) / p.drum_centre_distance_m + (
            0.0 if d.profile_is_regular else 1.0) + max(-d.preload_force_N, 0.0)
    return 1.0 / d.eta_E


def _run_de(ctx: Context, bounds: list[tuple[float, float]], label: str) -> dict[str, Any]:
    s = ctx.settings
    n_gen = s.de_maxiter + 1
    history: list[float] = []
    with ctx.progress.task(f"optimisation: {label}", n_gen) as adv:
        def cb(intermediate_result: Any) -> None:
            history.append(float(intermediate_result.fun))
            adv()

        t0 = time.perf_counter()
        res = optimize.differential_evolution(
            _objective, bounds, seed=s.seed, popsize=s.de_popsize, maxiter=s.de_maxiter,
            tol=1e-12, atol=0.0, polish=False, updating="deferred", workers=1, callback=cb,
            init="sobol" if s.de_popsize * len(bounds) >= 16 else "latinhypercube")
        wall = time.perf_counter() - t0
    p = _design_params(res.x)
    d = synthesize(p)
    return {"label": label, "x": dict(zip(OPT_BOUNDS, map(float, res.x), strict=True)),
            "eta_E": d.eta_E, "objective": float(res.fun), "nfev": int(res.nfev),
            "nit": int(res.nit), "feasible": d.feasible, "preload_force_N": d.preload_force_N,
            "M_0": d.preload_torque_Nm, "F_y": p.design_foot_force_N,
            "E_d": d.target_energy_J, "history": history, "wall_s": wall,
            "bounds": {n: b for n, b in zip(OPT_BOUNDS, bounds, strict=True)},
            "message": str(res.message)}


def compute(ctx: Context) -> dict[str, Any]:
    """Two seeded runs of Eq 32 (the bounds as stated, and m capped at Table 2's 0.9 kg), and
    Eq 32 evaluated at Table 2's own design."""
    bounds = [(lo, hi) for lo, hi, _ in OPT_BOUNDS.values()]
    run1 = _run_de(ctx, bounds, "bounds as stated")
    capped = list(bounds)
    capped[2] = (OPT_BOUNDS["m"][0], PV.TABLE2_OPTIMISED["m"][0])
    run2 = _run_de(ctx, capped, "m capped at Table 2's 0.9 kg")
    # the objective depends on m alone: evaluate it at Table 2's r, r1, w, s, Y_d with run 1's m
    t2 = [PV.TABLE2_OPTIMISED[n][0] for n in OPT_BOUNDS]
    t2_with_m1 = list(t2)
    t2_with_m1[2] = run1["x"]["m"]
    eta_t2 = 1.0 / _objective(t2)
    eta_t2_m1 = 1.0 / _objective(t2_with_m1) if _objective(t2_with_m1) < 10 else math.nan
    f_max, k = BASE.spring_max_force_N, BASE.spring_stiffness_N_per_m
    m_limit = 3.0 * f_max**2 / (2.0 * k) / (BASE.gravity_m_s2 * BASE.drop_height_m)
    return {"run1": run1, "run2": run2, "capped": capped, "eta_t2": eta_t2,
            "eta_t2_m1": eta_t2_m1, "m_limit": m_limit}


def plot(ctx: Context, data: dict[str, Any]) -> str:
    plt = style.pyplot()
    run1, run2 = data["run1"], data["run2"]
    fig, ax = plt.subplots(figsize=(4.6, 3.0))
    for run, ls in ((run1, "-"), (run2, "--")):
        ax.plot(range(1, len(run["history"]) + 1), [1.0 / f for f in run["history"]], ls=ls,
                marker="o", ms=3, label=run["label"])
    ax.axhline(PV.TABLE2_CHARACTERISTICS["eta_E"][0], color="red", lw=1.0,
               label="Table 2 η_E")
    ax.axhline(0.5, color="grey", lw=0.8, ls=":", label="η_E limit 1/2 (no preload)")
    ax.set_xlabel("generation")
    ax.set_ylabel("best η_E [-]")
    ax.set_title("Eqs 31-33: differential evolution")
    ax.legend()
    return ctx.save_fig(fig, "optimisation_convergence.png")


def describe(ctx: Context, data: dict[str, Any], name: str) -> tuple[list[Comparison], str]:
    """Each optimised value against Table 2's (registered in ``ctx``), and the Markdown."""
    run1, run2, capped = data["run1"], data["run2"], data["capped"]
    eta_t2, eta_t2_m1, m_limit = data["eta_t2"], data["eta_t2_m1"], data["m_limit"]
    where = "Table 2 (optimisation)"
    opt_cmp = []
    for run in (run1, run2):
        for n in OPT_BOUNDS:
            opt_cmp.append(ctx.compare(
                f"{where}, {run['label']}", n, PV.TABLE2_OPTIMISED[n][0], run["x"][n],
                PV.TABLE2_OPTIMISED[n][1], f"{REASON_PAPER}; {REASON_UNSTATED}",
                "Eq 32 depends on m alone (1/eta_E = F_max^2 / ((m/3) g H k)); the other five "
                "parameters only need to give a buildable drum, so the optimiser stops anywhere "
                "in that set, and the paper's bounds of Eq 33 are not given."))
        opt_cmp.append(ctx.compare(f"{where}, {run['label']}", "eta_E",
                                   PV.TABLE2_CHARACTERISTICS["eta_E"][0], run["eta_E"], "-",
                                   f"{REASON_PAPER}; {REASON_UNSTATED}",
                                   "eta_E rises with m up to 1/2, where the preload vanishes; "
                                   "the paper's value is reached at its m = 0.9 kg."))
    rows = []
    for n, (lo, hi, _) in OPT_BOUNDS.items():
        rows.append([n, PV.TABLE2_OPTIMISED[n][1], num(PV.TABLE2_OPTIMISED[n][0]),
                     f"[{num(lo)}, {num(hi)}]", num(run1["x"][n]),
                     f"[{num(capped[list(OPT_BOUNDS).index(n)][0])}, "
                     f"{num(capped[list(OPT_BOUNDS).index(n)][1])}]", num(run2["x"][n])])
    rows.append(["η_E", "-", pct(PV.TABLE2_CHARACTERISTICS["eta_E"][0], 3, False), "",
                 pct(run1["eta_E"], 3, False), "", pct(run2["eta_E"], 3, False)])
    rows.append(["M_0 (drum at touchdown)", "N m", num(PV.TABLE2_CHARACTERISTICS["M_0"][0]), "",
                 num(run1["M_0"]), "", num(run2["M_0"])])
    rows.append(["F_y = E_d / Y_d", "N", num(PV.TABLE2_CHARACTERISTICS["F_y"][0]), "",
                 num(run1["F_y"]), "", num(run2["F_y"])])
    rows.append(["spring preload F_1,p", "N", "—", "", num(run1["preload_force_N"]), "",
                 num(run2["preload_force_N"])])
    return opt_cmp, "\n".join([
        "## The design optimisation of Eqs 31-33",
        "",
        f"scipy's differential evolution (seed {ctx.settings.seed}, population "
        f"{ctx.settings.de_popsize} × 6, {ctx.settings.de_maxiter} generations, no polishing) "
        "minimises 1/η_E (Eq 32) over (r, r₁, m, w, s, Y_d) within the bounds below (the paper "
        "does not give its bounds). Each candidate is synthesised for F_c = E_d / Y_d with E_d = "
        "(m/3) g H, H = 0.5 m, and the fixed parameters of Table 2; a candidate whose spring "
        "cannot hold the energy, whose profile is not real (|dg/dα| ≥ C_d) or not regular is "
        "penalised.",
        "",
        md_table(["parameter", "unit", "Table 2", "bounds (run 1)", "run 1",
                   "bounds (run 2)", "run 2"], rows),
        "",
        f"![optimisation]({name})",
        "",
        f"η_E = E_d k / F_max² = (m/3) g H k / F_max² depends on m alone: at Table 2's design "
        f"η_E = {pct(eta_t2, 3, False)}; Table 2's r, r₁, w, s, Y_d with run 1's m give "
        f"{pct(eta_t2_m1, 3, False)} (run 1: {pct(run1['eta_E'], 3, False)}). The objective "
        f"grows with m until the preload F_1,p vanishes at m = {num(m_limit, 5)} kg "
        f"(η_E = 1/2), so run 1 ends near that mass ({num(run1['x']['m'], 5)} kg) and the other "
        "five parameters stop wherever the population was when the drum became buildable; with "
        f"m capped at Table 2's 0.9 kg (run 2) η_E = {pct(run2['eta_E'], 3, False)}, Table 2's "
        "value, again with arbitrary r, r₁, w, s, Y_d. Table 2's optimised values therefore "
        "cannot be recovered from Eq 32: only its m and η_E are determined (by the bound).",
        "",
    ])


def section(ctx: Context) -> None:
    data = compute(ctx)
    name = plot(ctx, data)
    opt_cmp, text = describe(ctx, data, name)
    ctx.save_csv("optimisation.csv", [c.row() for c in opt_cmp])
    run1, run2 = data["run1"], data["run2"]
    eta_t2, eta_t2_m1, m_limit = data["eta_t2"], data["eta_t2_m1"], data["m_limit"]
    ctx.data["optimisation"] = {
        "file": name, "runs": [{k: v for k, v in r.items()} for r in (run1, run2)],
        "eta_E_table2": eta_t2, "eta_E_table2_with_run1_mass": eta_t2_m1,
        "mass_at_zero_preload_kg": m_limit, "seed": ctx.settings.seed,
    }
    ctx.report["optimisation"] = text
