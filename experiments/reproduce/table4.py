"""Table 4: the iso-energetic comparison of the spring designs (Sec 4.2-4.3, Eqs 34-36).

Every row is fitted with :mod:`experiments.reproduce.fit` to the reference's E_d* and Y_d*; the
section also fits the Eq 27 variant of the VRD rows, measures the reference's sensitivity to the
values the paper does not give, and recomputes the paper's own percentages from its printed
values. No figure: Figures 8-10 and 12 draw these rows.
"""

from __future__ import annotations

import json
from typing import Any

from .. import paper_values as PV
from .context import BASE, REASON_MODEL, REASON_PAPER, REASON_UNSTATED, Context, dev
from .fit import LEG_MASS_FACTORS, add_eps, drop_for_stroke, fit_rows, reference, row_specs
from .markdown import md_table, num, pct

__all__ = [
    "compute",
    "describe",
    "fitted_rows",
    "json_row",
    "paper_row",
    "paper_self_checks",
    "section",
    "sensitivity",
    "theoretical_row",
]


# ============================================================================= compute ==
def fitted_rows(ctx: Context) -> dict[str, Any]:
    """Every Table 4 row and the Eq 27 VRD rows, fitted (cached in ``ctx``)."""
    if "table4" in ctx.cache:
        return ctx.cache["table4"]
    ref = reference(ctx)
    y_star, e_star, h0 = ref["Y_d_star"], ref["E_d_star"], ref["H_star"]
    rows = fit_rows(ctx, row_specs(ref, eq27=False), y_star, e_star, h0, "Table 4 fits (Eqs 35-36)")
    for r, spec in zip(rows, row_specs(ref, eq27=False), strict=True):
        r["paper_key"] = spec.paper_key
    by_key = {r["key"]: r for r in rows}
    add_eps(rows, {True: by_key["vrd-damped"], False: by_key["vrd-undamped"]})
    eq27_specs = row_specs(ref, eq27=True)
    eq27 = fit_rows(ctx, eq27_specs, y_star, e_star, h0, "Table 4, Eq 27 VRD fits")
    for r, spec in zip(eq27, eq27_specs, strict=True):
        r["paper_key"] = spec.paper_key
    e_by = {r["key"]: r for r in eq27}
    add_eps(eq27, {True: e_by["vrd-eq27-damped"], False: e_by["vrd-eq27-undamped"]})
    out = {"rows": rows, "by_key": by_key, "eq27": eq27, "eq27_by_key": e_by}
    ctx.cache["table4"] = out
    return out



def sensitivity(ctx: Context) -> list[dict[str, Any]]:
    """The reference with one parameter the paper does not give changed (H refitted to Y_d*)."""
    if "sensitivity" in ctx.cache:
        return ctx.cache["sensitivity"]
    rod = BASE.leg_mass_kg * BASE.leg_length_m**2 / 12.0
    cases = [
        ("as modelled", {}),
        ("leg mass at 1/4 of the leg from the hinge", {"leg_mass_position": 0.25}),
        ("leg mass at 3/4 of the leg", {"leg_mass_position": 0.75}),
        ("leg mass at the foot", {"leg_mass_position": 1.0}),
        ("leg as a point mass (no own inertia)", {"leg_inertia_kgm2": 0.0}),
        ("leg inertia x 4", {"leg_inertia_kgm2": 4.0 * rod}),
        ("preload sharpness f = 50 /rad", {"preload_sharpness_per_rad": 50.0}),
        ("preload sharpness f = 5000 /rad", {"preload_sharpness_per_rad": 5000.0}),
        ("ground damping x 10", {"ground_damping_Ns_per_m": 10.0 * BASE.ground_damping_Ns_per_m}),
    ]
    rows = []
    with ctx.progress.task("sensitivity to unstated values", len(cases)) as adv:
        for label, change in cases:
            b = BASE.replace(**change)
            h, err = drop_for_stroke(ctx, b, BASE.stroke_m)
            m = ctx.one(b.replace(drop_height_m=h))
            rows.append({"case": label, "change": change, "drop_height_m": h, "D": m.D,
                         "E_d": m.E_d, "peak_deceleration": m.peak_deceleration_stroke,
                         "eta_E_eff": m.eta_E_eff, "theoretical_best": m.theoretical_best,
                         "fit_error": err})
            adv()
    ctx.cache["sensitivity"] = rows
    return rows



def paper_row(key: str | None) -> dict[str, Any]:
    """The printed Table 4 row of ``key`` ({} if none)."""
    for r in PV.TABLE4:
        if r["key"] == key:
            return r
    return {}


def json_row(r: dict[str, Any]) -> dict[str, Any]:
    pr = paper_row(r.get("paper_key"))
    paper = {k: pr.get(k) for k in ("label", "lambda1_name", "lambda1", "lambda2_name", "lambda2",
                                    "peak_deceleration", "eps_peak", "eta_E_eff", "eps_eta",
                                    "eps_vs")} if pr else {}
    paper["rebound_height"] = None  # the paper prints none
    return {
        "config": r["config"], "key": r["key"], "label": r["label"], "damped": r["damped"],
        "spring_model": r["spring_model"], "leg_mass_kg": r["leg_mass_kg"],
        "lambda1_name": r["lambda1_name"], "lambda1": r["lambda1"],
        "lambda2_name": "D", "lambda2": r["lambda2"], "fit_error": r["fit_error"],
        "fitted": r["fitted"], "fit_parameter": r["fit_parameter"],
        "drop_height_m": r["drop_height_m"], "Y_d": r["Y_d"], "E_d": r["E_d"],
        "peak_deceleration": r["peak_deceleration"],
        "peak_deceleration_run": r["peak_deceleration_run"],
        "theoretical_best": r["theoretical_best"], "eps_peak": r["eps_peak"],
        "eta_E_eff": r["eta_E_eff"], "eps_eta": r["eps_eta"], "eps_vs": r["eps_vs"],
        "rebound_height": r["rebound_height"], "bottomed_out": r["bottomed_out"],
        "crashed": r["crashed"], "paper": paper,
    }


def theoretical_row(ref: dict[str, Any]) -> dict[str, Any]:
    m = ref["metrics"]
    tb = PV.TABLE4_THEORETICAL_BEST
    return {
        "config": "theoretical best", "key": "theoretical-best", "label": tb["label"],
        "damped": False, "spring_model": None, "leg_mass_kg": None, "lambda1_name": None,
        "lambda1": None, "lambda2_name": "D", "lambda2": None, "fit_error": None, "fitted": False,
        "fit_parameter": {}, "drop_height_m": ref["H_star"], "Y_d": ref["Y_d_star"],
        "E_d": None, "peak_deceleration": m.theoretical_best, "peak_deceleration_run": None,
        "theoretical_best": m.theoretical_best, "eps_peak": None, "eta_E_eff": 1.0,
        "eps_eta": None, "eps_vs": None, "rebound_height": None, "bottomed_out": None,
        "crashed": None,
        "paper": {"label": tb["label"], "peak_deceleration": tb["peak_deceleration"],
                  "eta_E_eff": tb["eta_E_eff"], "rebound_height": None},
    }


def paper_self_checks() -> list[dict[str, Any]]:
    """Recompute the paper's percentages from its own printed values."""
    rows = []
    paper = {r["key"]: r for r in PV.TABLE4}
    best = PV.TABLE4_THEORETICAL_BEST["peak_deceleration"]
    for r in PV.TABLE4:
        if r["eps_vs"] == "reference":
            ref = paper["vrd-damped" if r["damped"] else "vrd-undamped"]
            eps_p = r["peak_deceleration"] / ref["peak_deceleration"] - 1.0
            eps_e = r["eta_E_eff"] / ref["eta_E_eff"] - 1.0
        else:
            eps_p = r["peak_deceleration"] / best - 1.0
            eps_e = r["eta_E_eff"] - 1.0
        rows.append({
            "key": r["key"], "label": r["label"], "damped": r["damped"],
            "eps_peak_printed": r["eps_peak"], "eps_peak_recomputed": eps_p,
            "eps_eta_printed": r["eps_eta"], "eps_eta_recomputed": eps_e,
            "eta_printed": r["eta_E_eff"],
            "best_over_peak": best / r["peak_deceleration"],
            "consistent": abs(eps_p - r["eps_peak"]) < 5e-4 and abs(eps_e - r["eps_eta"]) < 5e-4,
        })
    return rows




def compute(ctx: Context) -> dict[str, Any]:
    """The reference, the fitted rows, the sensitivity study and the paper's self-checks."""
    return {"ref": reference(ctx), "t4": fitted_rows(ctx), "sens": sensitivity(ctx),
            "checks": paper_self_checks()}


# ============================================================================ describe ==
def describe(ctx: Context, data: dict[str, Any]) -> str:
    """Every row compared with the paper (registered in ``ctx``) and the section's Markdown."""
    ref, t4, sens, checks = data["ref"], data["t4"], data["sens"], data["checks"]
    rows, eq27 = t4["rows"], t4["eq27"]
    m_ref = ref["metrics"]
    mt = BASE.total_mass_per_leg_kg
    g = BASE.gravity_m_s2
    e2 = PV.TABLE2_CHARACTERISTICS["E_d"][0]
    where = "Table 4"

    lam_reason = (
        f"lambda_1 is whatever makes this model's Y_d and E_d equal the reference's. It carries "
        f"the reference's E_d* = {num(ref['E_d_star'])} J (the simulated Eq 28 of the "
        f"synthesised drum at Y_d* = {num(ref['Y_d_star'])} m) and the energy the leg, the "
        f"hinge and the ground take, which depend on the leg's mass position and inertia and the "
        f"preload sharpness f, none of them given by the paper.")
    d_reason = (
        f"D = H + Y_d, and in this model E_d is close to (m/3 + m_l) g D "
        f"({num(mt * g * m_ref.D)} J against E_d* = {num(ref['E_d_star'])} J for the "
        f"reference): the fitted D is set by E_d*. The paper's D values correspond to E_d = "
        f"{num(mt * g * PV.TABLE4[3]['lambda2'])}"
        f" J, close to Table 2's design energy {num(e2)} J (which a drop that uses Y_d = "
        f"{num(BASE.stroke_m)} m exceeds by the weight's work over the stroke and the damping), "
        f"and are below Table 2's own D = {num(PV.TABLE2_CHARACTERISTICS['D'][0])} m for the "
        f"same design.")
    peak_reason_base = (
        "The peak comes from the first milliseconds after touchdown, when the light leg strikes "
        "the ground and rings (see Figure 9); its height depends on where the leg's mass sits, "
        "its inertia and the preload sharpness f, which the paper does not give (the sensitivity "
        f"table below spans {num(min(s['peak_deceleration'] for s in sens))} to "
        f"{num(max(s['peak_deceleration'] for s in sens))} m/s^2 for the reference).")
    eta_reason = (
        "eta_E,eff is read here as theoretical best / peak (Eq 4 applied to the deceleration "
        "history); the paper's printed values do not follow from its own peaks this way (e.g. "
        f"{num(PV.TABLE4_THEORETICAL_BEST['peak_deceleration'])} / "
        f"{num(PV.TABLE4[3]['peak_deceleration'])} = "
        f"{pct(checks[3]['best_over_peak'], 2, False)} against the printed "
        f"{pct(PV.TABLE4[3]['eta_E_eff'], 2, False)}), and the peak itself differs.")

    def compare_rows(rs: list[dict[str, Any]], label_prefix: str) -> None:
        for r in rs:
            pr = paper_row(r["paper_key"])
            w = f"{where}{label_prefix}, {r['label']}, {'damped' if r['damped'] else 'undamped'}"
            lam_r = lam_reason
            if r["spring_model"] == "vrd":
                lam_r = (
                    "The paper's VRD rows carry a fitted M_0 of Eq 27; here the VRD rows are the "
                    "synthesised drum, whose M_0 is its torque at touchdown (the reference is not "
                    "fitted; the other VRD rows fit the drum's design force F_c). The Eq 27 "
                    "variant is fitted below. " + lam_reason)
            ctx.compare(w, f"lambda1 ({r['lambda1_name']})", pr["lambda1"], r["lambda1"],
                        "N m/rad" if r["lambda1_name"] == "k_p" else "N m", REASON_MODEL, lam_r)
            ctx.compare(w, "lambda2 (D)", pr["lambda2"], r["lambda2"], "m",
                        f"{REASON_PAPER}; {REASON_MODEL}", d_reason)
            ctx.compare(w, "peak deceleration", pr["peak_deceleration"], r["peak_deceleration"],
                        "m/s^2", REASON_UNSTATED,
                        peak_reason_base
                        + f" This row's peak: {num(r['peak_deceleration'])} m/s^2.")
            ctx.compare(w, "eta_E,eff", pr["eta_E_eff"], r["eta_E_eff"], "-",
                        f"{REASON_PAPER}; {REASON_UNSTATED}", eta_reason)

    compare_rows(rows, "")
    tb = PV.TABLE4_THEORETICAL_BEST
    ctx.compare(f"{where}, Theoretical best", "peak deceleration", tb["peak_deceleration"],
                m_ref.theoretical_best, "m/s^2", f"{REASON_PAPER}; {REASON_MODEL}",
                f"v^2 / (2 Y_d*) at the reference drop H* = {num(ref['H_star'])} m; the paper's "
                f"Discussion prints {num(PV.TEXT_CLAIMS['theoretical_best_discussion']['value'])}"
                " m/s^2 for the same quantity.")
    compare_rows(eq27, " (Eq 27 variant)")


    def table(rs: list[dict[str, Any]], with_best: bool) -> str:
        body = []
        for r in rs:
            pr = paper_row(r["paper_key"])
            body.append([
                r["label"], "yes" if r["damped"] else "no",
                f"{r['lambda1_name']} = {num(r['lambda1'])}",
                f"{pr['lambda1_name']} = {num(pr['lambda1'])}",
                num(r["lambda2"], 4), num(pr["lambda2"], 4),
                f"{r['fit_error']:.1e}",
                num(r["peak_deceleration"]), num(pr["peak_deceleration"]),
                pct(r["eps_peak"]) if r["eps_vs"] == "reference" else f"({pct(r['eps_peak'])})",
                pct(pr["eps_peak"]) if pr["eps_vs"] == "reference" else f"({pct(pr['eps_peak'])})",
                pct(r["eta_E_eff"], 2, False), pct(pr["eta_E_eff"], 2, False),
                pct(r["eps_eta"]) if r["eps_vs"] == "reference" else f"({pct(r['eps_eta'])})",
                pct(pr["eps_eta"]) if pr["eps_vs"] == "reference" else f"({pct(pr['eps_eta'])})",
                num(r["rebound_height"]), num(r["bottomed_out"]),
            ])
        if with_best:
            body.append(["Theoretical best", "—", "—", "—", "—", "—", "—",
                         num(m_ref.theoretical_best), num(tb["peak_deceleration"]), "—", "—",
                         "100.00 %", "100.00 %", "—", "—", "—", "—"])
        return md_table(
            ["spring design", "damped", "λ₁ model", "λ₁ paper", "λ₂ = D model [m]",
             "D paper [m]", "fit error (Eq 35)", "ÿ_G,max model [m/s²]", "paper",
             "ε_ÿ model", "ε_ÿ paper", "η_E,eff model", "paper", "ε_η model", "ε_η paper",
             "rebound [m]", "bottomed out"], body)

    # deviation table of the main numbers
    dev_rows = []
    for r in rows:
        pr = paper_row(r["paper_key"])
        dev_rows.append([r["label"], "yes" if r["damped"] else "no",
                         pct(dev(r["lambda1"], pr["lambda1"])),
                         pct(dev(r["lambda2"], pr["lambda2"])),
                         pct(dev(r["peak_deceleration"], pr["peak_deceleration"])),
                         pct(dev(r["eta_E_eff"], pr["eta_E_eff"]))])
    dev_rows.append(["Theoretical best", "—", "—", "—",
                     pct(dev(m_ref.theoretical_best, tb["peak_deceleration"])), "—"])
    damped_rows = [r for r in rows if r["damped"] and r["leg_mass_factor"] == 1.0]
    best_damped = min(damped_rows, key=lambda r: r["peak_deceleration"])
    leg_series = [t4["by_key"]["vrd-damped"]] + [t4["by_key"][f"vrd-leg-{f}"]
                                                 for f in LEG_MASS_FACTORS]
    sens_rows = [[s["case"], num(s["drop_height_m"]), num(s["D"]), num(s["E_d"]),
                  num(s["peak_deceleration"]), pct(s["eta_E_eff"], 2, False)] for s in sens]
    check_rows = [[c["label"], "yes" if c["damped"] else "no", pct(c["eps_peak_printed"]),
                   pct(c["eps_peak_recomputed"]), pct(c["eps_eta_printed"]),
                   pct(c["eps_eta_recomputed"]), "yes" if c["consistent"] else "**no**"]
                  for c in checks]
    lines = [
        "## Table 4: the iso-energetic comparison",
        "",
        f"Reference (E_d*, Y_d*): the synthesised Table 2 drum, damped, at H* = "
        f"{num(ref['H_star'], 7)} m, where its chassis travel from touchdown to the inversion "
        f"point equals the design stroke Y_d* = {num(ref['Y_d_star'])} m (|error| "
        f"{ref['fit_error']:.1e}); its Eq 28 gives E_d* = {num(ref['E_d_star'], 7)} J. Every "
        "other row fits (λ₁, H) with Eqs 35-36 to the same E_d* and Y_d*; its λ₂ is reported as "
        "D = H + Y_d. ÿ_G,max is the largest kinematic deceleration from touchdown to the "
        "inversion point; η_E,eff = (v²/2Y_d) / ÿ_G,max; ε is signed as the paper prints it, "
        "against the VRD row of the same damping, or in parentheses against the row's own "
        "theoretical best v²/(2Y_d).",
        "",
        table(rows, True),
        "",
        "Deviation of the model from the paper, (model - paper) / |paper|:",
        "",
        md_table(["spring design", "damped", "λ₁", "λ₂ = D", "ÿ_G,max", "η_E,eff"], dev_rows),
        "",
        f"In this model the lowest damped peak is that of **{best_damped['label']}** "
        f"({num(best_damped['peak_deceleration'])} m/s^2; the synthesised VRD: "
        f"{num(t4['by_key']['vrd-damped']['peak_deceleration'])} m/s^2). Lighter legs bring "
        "the VRD peak down: " + ", ".join(
            f"m_l = {num(r['leg_mass_kg'], 3)} kg: {num(r['peak_deceleration'])} m/s^2"
            for r in leg_series) + f" (theoretical best {num(m_ref.theoretical_best)} m/s^2).",
        "",
        "### The VRD rows with the Eq 27 approximation (λ₁ = M_0 fitted, k of Eq 27 from its "
        "least-squares fit to the drum)",
        "",
        "The paper's VRD rows print a fitted λ₁ = M_0, so the paper's simulator ran Eq 27 for "
        "them. The same rows with Eq 27 (k = "
        f"{num(ref['design'].eq27_rate_Nm_per_rad)} N m/rad), fitted to the same E_d*, Y_d*:",
        "",
        table(eq27, False),
        "",
        "### Sensitivity of the reference to values the paper does not give",
        "",
        "The reference with one value changed, H refitted so that Y_d = Y_d*:",
        "",
        md_table(["case", "H [m]", "D [m]", "E_d [J]", "ÿ_G,max [m/s²]", "η_E,eff"], sens_rows),
        "",
        "### The paper's percentages recomputed from its own printed values",
        "",
        md_table(["row", "damped", "ε_ÿ printed", "ε_ÿ recomputed", "ε_η printed",
                   "ε_η recomputed", "consistent"], check_rows),
        "",
        f"Theoretical best: Table 4 prints {num(tb['peak_deceleration'])} m/s^2, the Discussion "
        f"{num(PV.TEXT_CLAIMS['theoretical_best_discussion']['value'])} m/s^2.",
        "",
        "Reasons for the numbers of this table that do not reproduce (see also the closing list):",
        "",
        f"- **λ₁** ({REASON_MODEL}): {lam_reason}",
        f"- **λ₂ = D** ({REASON_PAPER}; {REASON_MODEL}): {d_reason}",
        f"- **ÿ_G,max and ε_ÿ** ({REASON_UNSTATED}): {peak_reason_base}",
        f"- **η_E,eff and ε_η** ({REASON_PAPER}; {REASON_UNSTATED}): {eta_reason}",
        "",
    ]
    return "\n".join(lines)


# ============================================================================= section ==
def _flat(j: dict[str, Any]) -> dict[str, Any]:
    out = {k: v for k, v in j.items() if k not in ("paper", "fit_parameter")}
    for k, v in (j.get("fit_parameter") or {}).items():
        out[f"fit_{k}"] = v
    for k, v in j["paper"].items():
        out[f"paper_{k}"] = v
    return out


def section(ctx: Context) -> None:
    data = compute(ctx)
    text = describe(ctx, data)
    ref, t4, sens = data["ref"], data["t4"], data["sens"]
    m_ref = ref["metrics"]
    json_rows = [json_row(r) for r in t4["rows"]] + [theoretical_row(ref)]
    eq27_json = [json_row(r) for r in t4["eq27"]]
    ctx.data["table4"] = json_rows
    ctx.data["table4_eq27"] = eq27_json
    ctx.data["reference"] = {
        "H_star": ref["H_star"], "Y_d_star": ref["Y_d_star"], "E_d_star": ref["E_d_star"],
        "D": m_ref.D, "theoretical_best": m_ref.theoretical_best, "fit_error": ref["fit_error"],
    }
    ctx.data["table4_sensitivity"] = sens
    ctx.data["table4_paper_self_checks"] = data["checks"]
    ctx.save_csv("table4.csv", [_flat(j) for j in json_rows])
    ctx.save_csv("table4_eq27.csv", [_flat(j) for j in eq27_json])
    ctx.save_csv("table4_sensitivity.csv",
                 [{k: (json.dumps(v) if isinstance(v, dict) else v) for k, v in s.items()}
                  for s in sens])
    ctx.report["table4"] = text
