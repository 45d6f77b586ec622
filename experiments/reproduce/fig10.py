"""Figure 10: deceleration and deceleration energy (Eq 28) of the damped configurations against
the theoretical best profile (Eq 30), on the runs of Figure 9."""

from __future__ import annotations

from typing import Any

import numpy as np

from . import style
from .context import Context
from .fig9 import ROWS, damped_histories
from .markdown import num

__all__ = ["compute", "describe", "plot", "section"]


def compute(ctx: Context) -> dict[str, Any]:
    hs = damped_histories(ctx)
    rows = []
    for key, _ in ROWS:
        h = hs[key]
        i_inv = int(np.searchsorted(h["t"], h["t_inv"]))
        rows.append({"config": key,
                     "E_d_at_inversion": float(h["E_d"][min(i_inv, len(h["t"]) - 1)]),
                     "E_d_th_final": float(h["E_th"][-1]), "E_d_metric": h["metrics"].E_d})
    return {"histories": hs, "rows": rows}


def plot(ctx: Context, data: dict[str, Any]) -> str:
    plt = style.pyplot()
    hs = data["histories"]
    fig, axes = plt.subplots(2, 4, figsize=(11, 4.8), sharex=True, sharey="row")
    for j, (key, title) in enumerate(ROWS):
        h = hs[key]
        top, bot = axes[0, j], axes[1, j]
        top.plot(h["t"], h["acc"], color="tab:blue", lw=0.9, label="ÿ_G")
        top.plot(h["t"], h["a_th"], color="red", lw=1.3, label="theoretical best ÿ_G,th")
        bot.plot(h["t"], h["E_d"], color="tab:blue", lw=1.2, label="E_d (Eq 28)")
        bot.plot(h["t"], h["E_th"], color="red", lw=1.3, label="E_d,th")
        for ax in (top, bot):
            ax.axvline(h["t_inv"], color="k", lw=1.0, ls="-.", label="inversion point")
        top.set_title(title)
        bot.set_xlabel("time since touchdown [s]")
    axes[0, 0].set_ylabel("deceleration ÿ_G [m/s²]")
    axes[1, 0].set_ylabel("deceleration energy E_d [J]")
    axes[0, 0].legend(loc="upper right")
    axes[1, 0].legend(loc="lower right")
    fig.suptitle("Figure 10: ÿ_G and E_d against the theoretical best (damped configurations)",
                 y=1.01)
    return ctx.save_fig(fig, "fig10_energy_time_histories.png")


def describe(data: dict[str, Any], name: str) -> str:
    return "\n".join([
        "## Figure 10: deceleration and deceleration energy against the theoretical best",
        "",
        f"![Figure 10]({name})",
        "",
        "The theoretical best is the constant deceleration v²/(2Y_d) from touchdown to standstill "
        "in the row's own Y_d; E_d,th is its Eq 28, (m/3 + m_l)(g + ÿ_G,th) times the chassis "
        "travel. E_d at the inversion point against the theoretical total: " + "; ".join(
            f"{dict(ROWS)[r['config']]}: {num(r['E_d_metric'])} J against "
            f"{num(r['E_d_th_final'])} J" for r in data["rows"]) + ".",
        "",
    ])


def section(ctx: Context) -> None:
    data = compute(ctx)
    name = plot(ctx, data)
    ctx.data["fig10"] = {"file": name, "rows": data["rows"]}
    ctx.report["fig10"] = describe(data, name)
