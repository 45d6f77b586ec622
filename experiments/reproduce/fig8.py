"""Figure 8: the moment of every spring against the leg deflection (Sec 3.3, Eqs 25-27).

Every curve is the simulator's own torque function evaluated at the Table 4 fits: (a) the four
springs, (b) the synthesised drum against its Eq 27 approximation.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from vrd_gym.params import LanderParams
from vrd_gym.physics import kernel as K
from vrd_gym.physics.model import TableSet, pack
from vrd_gym.physics.synthesis import synthesize

from . import style, table4
from .context import BASE, Context
from .markdown import num

__all__ = ["compute", "describe", "plot", "section", "torque_curve"]

#: Panel (a): Table 4 row, colour, line style, label.
_CURVES = (
    ("linear-damped", "k", "-", "(A) linear"),
    ("zero-stiffness-damped", "tab:green", ":", "(C) preloaded, k_p = 0"),
    ("preloaded-damped", "tab:blue", "--", "(B) preloaded, M_0 = 1 N m"),
    ("vrd-damped", "tab:red", "-.", "(D) synthesised VRD"),
)
#: Panel (b): the Eq 27 rows, line style, label.
_EQ27 = (("vrd-eq27-damped", "--", "Eq 27, damped fit"),
         ("vrd-eq27-undamped", ":", "Eq 27, undamped fit"))


def torque_curve(p: LanderParams, phi: np.ndarray) -> np.ndarray:
    """The moment M_k(phi) exactly as the simulator evaluates it."""
    tables = TableSet()
    row = pack(p, tables)
    out = np.empty_like(phi)
    for i, x in enumerate(phi):
        v = K.spring_torque(float(x), row, tables.array)
        out[i] = v[0] if isinstance(v, tuple) else v
    return out


def compute(ctx: Context) -> dict[str, Any]:
    """The torque curves of the fitted rows over the stroke and a little beyond."""
    t4 = table4.fitted_rows(ctx)
    by, eq = t4["by_key"], t4["eq27_by_key"]
    dbeta = BASE.stroke_angle_rad
    phi = np.linspace(-0.08, dbeta * 1.04, 600)
    curves: dict[str, np.ndarray] = {"phi_rad": phi}
    for key, *_ in _CURVES:
        curves[key] = torque_curve(by[key]["params"], phi)
    for key, *_ in _EQ27:
        curves[key] = torque_curve(eq[key]["params"], phi)
    curves["vrd-eq27-least-squares"] = torque_curve(BASE.replace(spring_model="vrd-eq27"), phi)
    vrd = torque_curve(by["vrd-damped"]["params"], phi)
    inside = (phi >= 0) & (phi <= dbeta)
    rms = {k: float(np.sqrt(np.mean((curves[k][inside] - vrd[inside]) ** 2)))
           for k in ("vrd-eq27-damped", "vrd-eq27-undamped", "vrd-eq27-least-squares")}
    return {"phi": phi, "curves": curves, "vrd": vrd, "rms": rms, "by": by, "eq": eq,
            "design": synthesize(BASE)}


def plot(ctx: Context, data: dict[str, Any]) -> str:
    plt = style.pyplot()
    phi, curves, by, eq, d = data["phi"], data["curves"], data["by"], data["eq"], data["design"]
    dbeta = BASE.stroke_angle_rad
    deg = np.degrees(phi)
    fig, (a, b) = plt.subplots(1, 2, figsize=(9.0, 3.6))
    for key, color, ls, label in _CURVES:
        r = by[key]
        lam = f"{r['lambda1_name']} = {num(r['lambda1'], 3)}"
        a.plot(deg, curves[key], color=color, ls=ls, lw=1.5, label=f"{label} ({lam})")
    for ax in (a, b):
        ax.axvline(math.degrees(dbeta), color="grey", lw=0.8, ls=":")
        ax.set_xlabel("leg deflection φ from touchdown [deg]")
        ax.set_ylabel("moment ‖M_k‖ [N m]")
    a.set_title("(a) moment of every spring (damped fits)")
    a.legend(loc="upper left")
    b.plot(deg, data["vrd"], color="tab:red", lw=1.8, label="synthesised VRD (drum)")
    for key, ls, label in _EQ27:
        b.plot(deg, curves[key], ls=ls, lw=1.5,
               label=f"{label} (M_0 = {num(eq[key]['lambda1'], 3)} N m)")
    b.plot(deg, curves["vrd-eq27-least-squares"], color="grey", lw=1.0,
           label=f"Eq 27, least squares (M_0 = {num(d.eq27_preload_Nm, 3)}, "
                 f"k = {num(d.eq27_rate_Nm_per_rad, 3)})")
    b.set_title("(b) synthesised VRD against its Eq 27 approximation")
    b.legend(loc="upper left")
    fig.suptitle("Figure 8: moment against leg angle (dotted line: full stroke Δβ)", y=1.02)
    return ctx.save_fig(fig, "fig8_spring_moments.png")


def describe(data: dict[str, Any], name: str) -> str:
    d = data["design"]
    return "\n".join([
        "## Figure 8: moment against leg angle",
        "",
        f"![Figure 8]({name})",
        "",
        "Every curve is the simulator's own torque function evaluated at the fitted parameters. "
        f"The drum torque rises from {num(float(d.torque_Nm[0]))} N m at touchdown to "
        f"{num(float(d.torque_Nm[-1]))} N m at full stroke (the upward curvature the paper "
        "describes); in the simulator the preload engages through the arctan of Eq 26 over the "
        "first degree. RMS difference of the Eq 27 curves from the drum over the stroke: " +
        ", ".join(f"{k}: {num(v)} N m" for k, v in data["rms"].items()) + ". The sharpness f of "
        f"Eqs 26-27 is not given by the paper; the model uses f = "
        f"{num(BASE.preload_sharpness_per_rad)} /rad.",
        "",
    ])


def section(ctx: Context) -> None:
    data = compute(ctx)
    name = plot(ctx, data)
    curves, phi = data["curves"], data["phi"]
    ctx.save_csv("fig8_spring_moments.csv",
                 [{k: float(v[i]) for k, v in curves.items()} for i in range(len(phi))])
    ctx.data["fig8"] = {"file": name, "rms_vs_drum_Nm": data["rms"]}
    ctx.report["fig8"] = describe(data, name)
