"""Table 2: the reference design, its parameters and characteristics against the model's.

The synthesis numbers (E_d, F_y, eta_E, eta_E,eff) follow from Sec 3.1; M_0, D and the peak
deceleration are checked against the synthesised drum and the simulated Table 2 drop.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from .. import paper_values as PV
from .context import BASE, REASON_MODEL, REASON_PAPER, Comparison, Context
from .fit import reference
from .markdown import md_table, num, pct

__all__ = ["compute", "describe", "section"]


def compute(ctx: Context) -> dict[str, Any]:
    """The model's defaults beside Table 2's parameters, and what the characteristics need."""
    ref = reference(ctx)
    d = ref["design"]
    defaults = {
        "F_max": BASE.spring_max_force_N, "k": BASE.spring_stiffness_N_per_m,
        "phi": BASE.end_angle_deg, "g": BASE.gravity_m_s2, "H": BASE.drop_height_m,
        "c": BASE.hinge_damping_Nms_per_rad, "c_gd": BASE.ground_damping_Ns_per_m,
        "k_gd": BASE.ground_stiffness_N_per_m, "mu_gd": BASE.ground_friction,
        "r": BASE.leg_pulley_radius_m, "r1": BASE.spring_pulley_radius_m,
        "m": BASE.lander_mass_kg, "w": BASE.drum_centre_distance_m, "s": BASE.leg_length_m,
        "Y_d": BASE.stroke_m,
    }
    param_rows = []
    for name, (val, unit) in {**PV.TABLE2_FIXED, **PV.TABLE2_OPTIMISED}.items():
        param_rows.append([name, num(val), num(defaults[name]), unit,
                           "yes" if math.isclose(val, defaults[name], rel_tol=1e-12, abs_tol=1e-15)
                           else "no"])
    m_total = BASE.total_mass_per_leg_kg
    v0 = BASE.touchdown_speed_m_s
    torque = d.torque_Nm
    # where along the stroke the drum torque F_c s cos(theta) equals the paper's M_0
    theta = BASE.rest_angle_rad + d.phi_grid
    i_match = int(np.argmin(np.abs(torque - PV.TABLE2_CHARACTERISTICS["M_0"][0])))
    return {
        "ref": ref, "design": d, "table2_drop": ref["table2_drop_metrics"],
        "reference_drop": ref["metrics"], "param_rows": param_rows,
        "mean_torque": float(np.trapezoid(torque, d.phi_grid) / d.stroke_angle_rad),
        "theta_match": float(theta[i_match]), "phi_match": float(d.phi_grid[i_match]),
        "stop_distance": v0**2 / (2.0 * (BASE.design_foot_force_N / m_total - BASE.gravity_m_s2)),
        "weight_work": m_total * BASE.gravity_m_s2 * BASE.stroke_m,
        "ke_total": 0.5 * m_total * v0**2,
    }


def describe(ctx: Context, data: dict[str, Any]) -> tuple[list[Comparison], str]:
    """The characteristics compared with Table 2 (registered in ``ctx``) and the Markdown."""
    ref, d = data["ref"], data["design"]
    m2, mr = data["table2_drop"], data["reference_drop"]
    P2 = PV.TABLE2_CHARACTERISTICS
    where = "Table 2"
    torque = d.torque_Nm
    bottom_text = ("bottoms out" if m2.bottomed_out
                   else f"does not bottom out (Y_d = {num(m2.Y_d)} m)")
    out_rows: list[Comparison] = []

    def add(q: str, model: float, unit: str, what: str, cat: str = "", reason: str = "") -> None:
        out_rows.append(ctx.compare(where, q, P2[q][0], model, unit, cat, reason, what))

    add("E_d", d.target_energy_J, "J", "design energy F_c Y_d = (m/3) g H of the synthesis")
    add("M_0", d.preload_torque_Nm, "N m",
        "drum torque at touchdown (the preload torque the leg feels)", REASON_PAPER,
        f"The paper does not say how M_0 follows from the drum. The synthesis makes the drum "
        f"torque exactly F_c s cos(theta) (Eqs 7, 10): {num(d.preload_torque_Nm)} N m at "
        f"touchdown, {num(float(torque[-1]))} N m at full stroke, {num(data['mean_torque'])} N m "
        f"on average, {num(d.eq27_preload_Nm)} N m as the least-squares M_0 of Eq 27. The printed "
        f"{num(P2['M_0'][0])} N m is the drum torque only at theta = "
        f"{num(math.degrees(data['theta_match']), 3)} deg, "
        f"{num(math.degrees(data['phi_match']), 3)}"
        f" deg into the stroke, and Table 4 gives {num(PV.TABLE4[3]['lambda1'])} N m for the "
        f"same design.")
    add("F_y", BASE.design_foot_force_N, "N", "design foot force F_c = E_d / Y_d")
    add("eta_E", d.eta_E, "-", "Eq 4 for the spring (synthesis)")
    add("eta_E_eff", d.eta_E_eff_quasi_static, "-",
        "mean / max of the quasi-static foot force of the synthesised drum")
    add("D", m2.D, "m", "simulated, Table 2 drop H = 0.5 m", f"{REASON_MODEL}; {REASON_PAPER}",
        f"At H = 0.5 m the model's leg {bottom_text}: the "
        f"drum stores F_c Y_d = {num(d.target_energy_J)} J, the touchdown kinetic energy of the "
        f"chassis alone, while the ground has to stop the chassis and the leg "
        f"({num(data['ke_total'])} J) and take the weight's work over the stroke "
        f"({num(data['weight_work'])} J). "
        f"The printed D = {num(P2['D'][0])} m would mean a deceleration space of "
        f"{num(P2['D'][0] - 0.5)} m, {pct((P2['D'][0] - 0.5) / BASE.stroke_m, 0, False)} of "
        f"the design stroke, although a constant foot force F_y on m/3 + m_l needs "
        f"{num(data['stop_distance'])} m to stop the lander from "
        f"{num(BASE.touchdown_speed_m_s)} m/s; Table 4 prints "
        f"D = {num(PV.TABLE4[3]['lambda2'])} m for the same design.")
    add("peak_deceleration", m2.peak_deceleration_stroke, "m/s^2",
        "simulated, Table 2 drop H = 0.5 m", f"{REASON_MODEL}; {REASON_PAPER}",
        f"The model bottoms out at H = 0.5 m (see D), and at the reference drop H* = "
        f"{num(ref['H_star'])} m, where it uses exactly Y_d = {num(BASE.stroke_m)} m, its peak "
        f"is {num(mr.peak_deceleration_stroke)} m/s^2 (the leg strikes the ground, see "
        f"Table 4). Table 4 prints {num(PV.TABLE4[3]['peak_deceleration'])} m/s^2 for the same "
        f"design.")

    lines = [
        "## Table 2: the reference design",
        "",
        "The model's defaults against Table 2's parameters:",
        "",
        md_table(["parameter", "Table 2", "model default", "unit as printed", "equal"],
                 data["param_rows"]),
        "",
        "Characteristics (the model computes each; deviation = (model - paper) / |paper|):",
        "",
        md_table(["quantity", "paper", "model", "unit", "deviation", "within 2 %",
                  "model value is"],
                 [[c.quantity, num(c.paper, 6), num(c.model, 6), c.unit, pct(c.deviation),
                   "yes" if c.reproduced else "**no**", c.note] for c in out_rows]),
        "",
        f"The same design simulated at the reference drop H* = {num(ref['H_star'], 6)} m "
        f"(Y_d = Y_d* = {num(BASE.stroke_m)} m): D = {num(mr.D, 5)} m, E_d = "
        f"{num(mr.E_d, 5)} J, peak deceleration {num(mr.peak_deceleration_stroke)} m/s^2, "
        f"dynamic eta_E,eff = {pct(mr.eta_E_eff, 2, False)}. At Table 2's H = 0.5 m: "
        f"Y_d = {num(m2.Y_d, 5)} m, E_d = {num(m2.E_d, 5)} J, bottomed out: "
        f"{num(m2.bottomed_out)}, peak {num(m2.peak_deceleration_stroke)} m/s^2.",
        "",
    ]
    for c in out_rows:
        if not c.reproduced:
            lines += [f"- **{c.quantity}** ({c.reason_category}): {c.reason}"]
    return out_rows, "\n".join(lines) + "\n"


def section(ctx: Context) -> None:
    data = compute(ctx)
    comparisons, text = describe(ctx, data)
    ctx.save_csv("table2.csv", [c.row() for c in comparisons])
    mr = data["reference_drop"]
    ctx.data["table2"] = {
        "rows": [c.row() for c in comparisons],
        "reference_drop": {"H_star": data["ref"]["H_star"], "D": mr.D, "E_d": mr.E_d,
                           "peak_deceleration": mr.peak_deceleration_stroke,
                           "eta_E_eff": mr.eta_E_eff},
        "parameters_match_table2": all(r[4] == "yes" for r in data["param_rows"]),
    }
    ctx.report["table2"] = text
