"""Figure 12: the leg-mass series (m_l = 1, 0.5, 0.2, 0.1 m_l,ref with m/3 + m_l held constant),
deceleration against the theoretical best."""

from __future__ import annotations

from typing import Any

from . import style, table4
from .context import BASE, Context
from .fig9 import history
from .fit import LEG_MASS_FACTORS
from .markdown import num

__all__ = ["compute", "describe", "plot", "section"]

#: Table 4 row and panel title of each panel.
PANELS: tuple[tuple[str, str], ...] = (("vrd-damped", "(a) m_l = m_l,ref"),) + tuple(
    (f"vrd-leg-{f}", f"({c}) m_l = {f} m_l,ref")
    for f, c in zip(LEG_MASS_FACTORS, "bcd", strict=True))


def compute(ctx: Context) -> dict[str, Any]:
    t4 = table4.fitted_rows(ctx)
    rows, hs = [], {}
    with ctx.progress.task("time histories, Figure 12", len(PANELS)) as adv:
        for key, _ in PANELS:
            r = t4["by_key"][key]
            hs[key] = history(ctx, r["params"], ctx.settings.history_duration_s)
            rows.append({"config": key, "leg_mass_kg": r["leg_mass_kg"],
                         "peak_deceleration": r["peak_deceleration"],
                         "theoretical_best": r["theoretical_best"]})
            adv()
    return {"histories": hs, "rows": rows}


def plot(ctx: Context, data: dict[str, Any]) -> str:
    plt = style.pyplot()
    fig, axes = plt.subplots(1, 4, figsize=(11, 2.9), sharey=True)
    for ax, (key, title), r in zip(axes, PANELS, data["rows"], strict=True):
        h = data["histories"][key]
        ax.plot(h["t"], h["acc"], color="tab:blue", lw=0.9, label="ÿ_G")
        ax.plot(h["t"], h["a_th"], color="red", lw=1.3, label="theoretical best")
        ax.axvline(h["t_inv"], color="k", lw=1.0, ls="-.", label="inversion point")
        ax.set_title(f"{title} ({num(r['leg_mass_kg'] * 1e3, 3)} g)")
        ax.set_xlabel("time since touchdown [s]")
    axes[0].set_ylabel("deceleration ÿ_G [m/s²]")
    axes[0].legend(loc="upper right")
    fig.suptitle("Figure 12: leg-mass series (m/3 + m_l held constant, Table 4 fits)", y=1.03)
    return ctx.save_fig(fig, "fig12_leg_mass_series.png")


def describe(data: dict[str, Any], name: str) -> str:
    return "\n".join([
        "## Figure 12: the leg-mass series",
        "",
        f"![Figure 12]({name})",
        "",
        "The chassis share m/3 grows by what the leg loses (m/3 + m_l = "
        f"{num(BASE.total_mass_per_leg_kg)} kg); each row is refitted to E_d*, Y_d*. Peak "
        "against theoretical best: " + "; ".join(
            f"m_l = {num(r['leg_mass_kg'], 3)} kg: {num(r['peak_deceleration'])} against "
            f"{num(r['theoretical_best'])} m/s^2" for r in data["rows"]) + ".",
        "",
    ])


def section(ctx: Context) -> None:
    data = compute(ctx)
    name = plot(ctx, data)
    ctx.data["fig12"] = {"file": name, "rows": data["rows"]}
    ctx.report["fig12"] = describe(data, name)
