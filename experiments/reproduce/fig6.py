"""Figure 6: the synthesised VRD profile (Sec 3.1, Eqs 11-17) in its closed and open positions."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from vrd_gym.physics.synthesis import synthesize

from .. import paper_values as PV
from . import style
from .context import BASE, Context
from .markdown import num

__all__ = ["compute", "describe", "plot", "section"]


def compute(ctx: Context) -> dict[str, Any]:
    """The drum of Table 2, its profile at both ends of the stroke, its points as rows."""
    d = synthesize(BASE)
    rows = [{"alpha_rad": a, "beta_rad": b, "x_m": x, "y_m": y}
            for a, b, (x, y) in zip(d.alpha, d.beta, d.profile, strict=True)]
    return {"design": d, "rows": rows, "radius": np.hypot(d.profile[:, 0], d.profile[:, 1])}


def plot(ctx: Context, data: dict[str, Any]) -> str:
    plt = style.pyplot()
    d = data["design"]
    closed = d.profile_at(d.delta_alpha_rad) * 1e3
    opened = d.profile_at(0.0) * 1e3
    r1 = BASE.spring_pulley_radius_m * 1e3
    fig, ax = plt.subplots(figsize=(4.6, 4.2))
    ax.plot(closed[:, 0], closed[:, 1], color="tab:blue", lw=1.6,
            label=f"closed leg (α = Δα = {math.degrees(d.delta_alpha_rad):.1f}°, β = Δβ)")
    ax.plot(opened[:, 0], opened[:, 1], color="tab:red", lw=1.6, label="open leg (α = 0, β = 0)")
    t = np.linspace(0, 2 * np.pi, 200)
    ax.plot(r1 * np.cos(t), r1 * np.sin(t), color="k", lw=1.2, label=f"FRP₁ (r₁ = {r1:.1f} mm)")
    ax.plot([0], [0], "k+", ms=8, label="drum axis")
    cd = BASE.drum_centre_distance_m * 1e3
    ax.add_patch(plt.Circle((0, 0), cd, fill=False, ls=":", color="grey",
                            label=f"C_d = w = {cd:.0f} mm"))
    ax.set_aspect("equal")
    ax.set_xlabel("ζ₁ [mm]")
    ax.set_ylabel("ζ₂ [mm]")
    ax.set_title("Figure 6: synthesised VRD profile (Eqs 11-17)")
    ax.legend(loc="upper left", bbox_to_anchor=(1.02, 1.0))
    return ctx.save_fig(fig, "fig6_vrd_profile.png")


def describe(data: dict[str, Any], name: str) -> str:
    d, radius, n = data["design"], data["radius"], len(data["rows"])
    return "\n".join([
        "## Figure 6: the synthesised VRD",
        "",
        f"![Figure 6]({name})",
        "",
        f"Eq 11 integrated with Dormand-Prince from α = β = 0 at the end of the stroke; Δβ = "
        f"{num(math.degrees(d.stroke_angle_rad))}° (Eq 5), Δα = "
        f"{num(math.degrees(d.delta_alpha_rad))}° (Eq 14), {n} profile points at δα = "
        f"{PV.TEXT_CLAIMS['synthesis_step']['value']} rad, profile radius "
        f"{num(radius.min() * 1e3)}-{num(radius.max() * 1e3)} mm, spring preload F_1,p = "
        f"{num(d.preload_force_N)} N (Eq 9), feasible: {num(d.feasible)} (margin C_d - "
        f"max|dg/dα| = {num(d.min_centre_distance_margin_m * 1e3)} mm). The idler pulley and "
        "the cables of the paper's figure are not drawn: the paper does not place them.",
        "",
    ])


def section(ctx: Context) -> None:
    data = compute(ctx)
    name = plot(ctx, data)
    ctx.save_csv("fig6_vrd_profile.csv", data["rows"])
    d, radius = data["design"], data["radius"]
    ctx.data["fig6"] = {"file": name, "delta_alpha_rad": d.delta_alpha_rad,
                        "delta_beta_rad": d.stroke_angle_rad, "profile_points": len(data["rows"]),
                        "radius_min_m": float(radius.min()), "radius_max_m": float(radius.max()),
                        "feasible": d.feasible}
    ctx.report["fig6"] = describe(data, name)
