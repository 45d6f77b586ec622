"""Figure 9: chassis height and deceleration of the damped configurations against time.

Also the time histories Figures 10 and 12 draw (:func:`history`, :func:`damped_histories`): one
recorded drop per Table 4 fit, with Eq 28's running deceleration energy and the theoretical best
profile of Eq 30.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from vrd_gym.params import LanderParams
from vrd_gym.simulation import resolving_sim_dt, simulate_drop

from . import style, table4
from .context import Context
from .markdown import num

__all__ = ["ROWS", "compute", "damped_histories", "describe", "history", "plot", "section"]

#: The damped configurations of Figures 9 and 10: Table 4 row and panel title.
ROWS: tuple[tuple[str, str], ...] = (
    ("vrd-damped", "(a) VRD"),
    ("linear-damped", "(b) linear, no preload"),
    ("zero-stiffness-damped", "(c) preloaded, k_p = 0"),
    ("preloaded-damped", "(d) preloaded, k_p > 0"),
)


def history(ctx: Context, p: LanderParams, duration: float) -> dict[str, Any]:
    """One drop recorded at every step: y_G, y_G'', phi, E_d (Eq 28) and the theoretical best
    deceleration and energy (Eq 30) against time since touchdown (cached in ``ctx``)."""
    key = ("history", p, duration)
    if key in ctx.cache:
        return ctx.cache[key]
    r = simulate_drop(p, sim_dt=resolving_sim_dt(p, ctx.settings.sim_dt), duration_s=duration,
                      record_every=1)
    t = r.time - r.time[0]
    dy = np.diff(r.y, prepend=r.y[0])
    ed = np.cumsum(-r.ground_force * dy)
    m = r.metrics
    mt = p.total_mass_per_leg_kg
    a_th = m.theoretical_best
    v = m.touchdown_velocity
    t_th = v / a_th
    tt = np.minimum(t, t_th)
    e_th = mt * (p.gravity_m_s2 + a_th) * (v * tt - 0.5 * a_th * tt**2)
    h = {"t": t, "y": r.y, "acc": r.acceleration, "phi": r.phi, "E_d": ed,
         "a_th": np.where(t <= t_th, a_th, 0.0), "E_th": e_th,
         "t_inv": m.deceleration_time, "metrics": m, "t_th": t_th}
    ctx.cache[key] = h
    return h


def damped_histories(ctx: Context) -> dict[str, dict[str, Any]]:
    """The histories of :data:`ROWS` (cached in ``ctx``)."""
    if "fig9_histories" in ctx.cache:
        return ctx.cache["fig9_histories"]
    t4 = table4.fitted_rows(ctx)
    with ctx.progress.task("time histories, Figures 9-10", len(ROWS)) as adv:
        out = {}
        for key, _ in ROWS:
            out[key] = history(ctx, t4["by_key"][key]["params"], ctx.settings.history_duration_s)
            adv()
    ctx.cache["fig9_histories"] = out
    return out


def compute(ctx: Context) -> dict[str, Any]:
    hs = damped_histories(ctx)
    rows = []
    for key, _ in ROWS:
        m = hs[key]["metrics"]
        rows.append({"config": key, "inversion_time_s": m.deceleration_time,
                     "peak_deceleration": m.peak_deceleration_stroke, "Y_d": m.Y_d})
    return {"histories": hs, "rows": rows}


def plot(ctx: Context, data: dict[str, Any]) -> str:
    plt = style.pyplot()
    hs = data["histories"]
    fig, axes = plt.subplots(2, 4, figsize=(11, 4.8), sharex=True, sharey="row")
    for j, (key, title) in enumerate(ROWS):
        h = hs[key]
        top, bot = axes[0, j], axes[1, j]
        top.plot(h["t"], h["y"] * 1e3, color="tab:blue", lw=1.2, label="y_G")
        bot.plot(h["t"], h["acc"], color="tab:blue", lw=0.9, label="ÿ_G")
        for ax in (top, bot):
            ax.axvline(h["t_inv"], color="red", lw=1.2, label="inversion point")
        top.set_title(title)
        bot.set_xlabel("time since touchdown [s]")
    axes[0, 0].set_ylabel("chassis height y_G [mm]")
    axes[1, 0].set_ylabel("deceleration ÿ_G [m/s²]")
    axes[0, 0].legend(loc="upper right")
    axes[1, 0].legend(loc="upper right")
    fig.suptitle("Figure 9: damped configurations (Table 4 fits): y_G and ÿ_G against time",
                 y=1.01)
    return ctx.save_fig(fig, "fig9_damped_time_histories.png")


def describe(data: dict[str, Any], name: str) -> str:
    return "\n".join([
        "## Figure 9: y_G and ÿ_G of the damped configurations",
        "",
        f"![Figure 9]({name})",
        "",
        "Deceleration positive when the chassis is slowed (kinematic ÿ_G of the chassis); red "
        "line: the inversion point. " + "; ".join(
            f"{dict(ROWS)[r['config']]}: inversion {num(r['inversion_time_s'] * 1e3)} ms "
            f"after touchdown, peak {num(r['peak_deceleration'])} m/s^2" for r in data["rows"])
        + ".",
        "",
    ])


def section(ctx: Context) -> None:
    data = compute(ctx)
    name = plot(ctx, data)
    ctx.data["fig9"] = {"file": name, "rows": data["rows"]}
    ctx.report["fig9"] = describe(data, name)
