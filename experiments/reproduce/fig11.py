"""Figure 11: maps of the maximum deceleration over Table 5's lander mass x gravity and ground
stiffness x friction, and the Discussion's statements about them (Sec 4.4, Sec 5).

Batched drops of the reference drum at the reference drop H*, in tasks of the run's backend
(``--backend ray``: Ray tasks). A point is not feasible (set to zero, as the paper does) where
the leg passes its full stroke or the chassis reaches the ground.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from vrd_gym.params import LanderParams

from .. import paper_values as PV
from . import style
from .context import REASON_MODEL, REASON_PAPER, Comparison, Context
from .fit import reference
from .markdown import md_table, num, pct

__all__ = ["compute", "describe", "grid", "plot", "section"]


def grid(name: str, n: int) -> np.ndarray:
    """``n`` points over the Table 5 range of ``name``."""
    lo, hi, _ = PV.TABLE5[name]
    return np.linspace(lo, hi, n)


def _map(ctx: Context, base: LanderParams, xname: str, yname: str, shape: tuple[int, int],
         description: str) -> dict[str, np.ndarray]:
    xs, ys = grid(xname, shape[0]), grid(yname, shape[1])
    params = [base.replace(**{xname: float(x), yname: float(y)}) for y in ys for x in xs]
    with ctx.progress.task(description, len(params)) as adv:
        ms = ctx.metrics(params, ctx.settings.map_duration_s, adv, fan_out=True)
    shp = (len(ys), len(xs))
    return {
        "x": xs, "y": ys,
        "peak": np.array([m.peak_deceleration_stroke for m in ms]).reshape(shp),
        "crashed": np.array([m.crashed for m in ms]).reshape(shp),
        "bottomed": np.array([m.bottomed_out for m in ms]).reshape(shp),
        "Y_d": np.array([m.Y_d for m in ms]).reshape(shp),
    }


def _effect(values: np.ndarray, feasible: np.ndarray, axis_vals: np.ndarray) -> dict[str, Any]:
    """Relative change of the peak from the first to the last feasible point of a line."""
    idx = np.flatnonzero(feasible)
    if idx.size < 2:
        return {"effect": math.nan, "from": math.nan, "to": math.nan, "n_feasible": int(idx.size)}
    i0, i1 = idx[0], idx[-1]
    return {"effect": float(values[i1] / values[i0] - 1.0), "from": float(axis_vals[i0]),
            "to": float(axis_vals[i1]), "peak_from": float(values[i0]),
            "peak_to": float(values[i1]), "n_feasible": int(idx.size),
            "max_over_min": float(values[idx].max() / values[idx].min() - 1.0)}


def _friction_lock(p: LanderParams) -> float:
    """The friction coefficient above which the foot cannot slide at touchdown (friction cone:
    the ground force's moment about the hinge, s (F_n cos theta - mu F_n |sin theta|), vanishes)."""
    th = p.rest_angle_rad
    return math.cos(th) / abs(math.sin(th))


def compute(ctx: Context) -> dict[str, Any]:
    """Both maps at the reference drop, and the Discussion's effects measured on their lines."""
    ref = reference(ctx)
    base = ref["params"]
    s = ctx.settings
    mg = _map(ctx, base, "lander_mass_kg", "gravity_m_s2", s.mass_gravity_shape,
              "Figure 11a: mass x gravity")
    gr = _map(ctx, base, "ground_stiffness_N_per_m", "ground_friction", s.ground_shape,
              "Figure 11b: stiffness x friction")
    for d in (mg, gr):
        d["infeasible"] = d["crashed"] | d["bottomed"]
    # The Discussion's statements, measured on lines of the maps
    all_feasible_rows = [j for j in range(len(mg["y"])) if not mg["infeasible"][j, :].any()]
    jg = max(all_feasible_rows) if all_feasible_rows else 0
    im_ = int(np.argmin(np.abs(mg["x"] - base.lander_mass_kg)))
    jk = int(np.argmin(np.abs(gr["x"] - base.ground_stiffness_N_per_m)))
    eff = {
        "mass_effect": _effect(mg["peak"][jg, :], ~mg["infeasible"][jg, :], mg["x"]),
        "gravity_effect": _effect(mg["peak"][:, im_], ~mg["infeasible"][:, im_], mg["y"]),
        "friction_effect": _effect(gr["peak"][:, jk], ~gr["infeasible"][:, jk], gr["y"]),
        "stiffness_effect": _effect(gr["peak"][0, :], ~gr["infeasible"][0, :], gr["x"]),
    }
    counts = {
        name_: {"points": int(d["peak"].size), "infeasible": int(d["infeasible"].sum()),
                "crashed": int(d["crashed"].sum()), "bottomed_out": int(d["bottomed"].sum())}
        for name_, d in (("mass_gravity", mg), ("stiffness_friction", gr))
    }
    return {"base": base, "mg": mg, "gr": gr, "effects": eff, "lines": (jg, im_, jk),
            "counts": counts, "friction_lock_mu": _friction_lock(base)}


def plot(ctx: Context, data: dict[str, Any]) -> str:
    plt = style.pyplot()
    # matplotlib is optional (see style): imported with pyplot
    import matplotlib as mpl  # noqa: PLC0415
    from matplotlib.lines import Line2D  # noqa: PLC0415
    from matplotlib.patches import Patch  # noqa: PLC0415

    base, mg, gr = data["base"], data["mg"], data["gr"]
    fig, axes = plt.subplots(1, 2, figsize=(10.5, 4.0))
    panels = [(axes[0], mg, "lander mass m [kg]", "gravity g [m/s²]",
               (base.lander_mass_kg, base.gravity_m_s2), "(a) mass × gravity"),
              (axes[1], gr, "ground stiffness k_gd [N/m]", "ground friction μ_gd [-]",
               (base.ground_stiffness_N_per_m, base.ground_friction), "(b) stiffness × friction")]
    for ax, d, xl, yl, refpt, title in panels:
        shown = np.where(d["infeasible"], 0.0, d["peak"])  # the paper sets them to zero
        feas = shown[~d["infeasible"]]
        vmin = float(feas.min()) if feas.size else 1.0
        vmax = float(feas.max()) if feas.size else 2.0
        cmap = mpl.colormaps["viridis"].copy()
        cmap.set_under("lightgrey")
        dx = (d["x"][1] - d["x"][0]) / 2 if len(d["x"]) > 1 else 0.5
        dy = (d["y"][1] - d["y"][0]) / 2 if len(d["y"]) > 1 else 0.5
        extent = (d["x"][0] - dx, d["x"][-1] + dx, d["y"][0] - dy, d["y"][-1] + dy)
        im = ax.imshow(shown, origin="lower", aspect="auto", cmap=cmap, extent=extent,
                       vmin=vmin, vmax=max(vmax, vmin * 1.0001), interpolation="nearest")
        if d["crashed"].any():
            ax.contourf(d["x"], d["y"], d["crashed"].astype(float), levels=[0.5, 1.5],
                        colors="none", hatches=["xxx"])
        ax.plot(*refpt, marker="*", color="red", ms=10, ls="none")
        fig.colorbar(im, ax=ax, label="max deceleration ÿ_G,max [m/s²]", extend="min")
        ax.set_xlabel(xl)
        ax.set_ylabel(yl)
        ax.set_title(title)
        ax.grid(False)
        handles = [Patch(facecolor="lightgrey", label="not feasible (leg past its stroke), 0"),
                   Line2D([], [], color="red", marker="*", ls="none", label="reference design")]
        if d["crashed"].any():
            handles.insert(1, Patch(facecolor="lightgrey", hatch="xxx",
                                    label="chassis reaches the ground"))
        ax.legend(handles=handles, loc="upper center", bbox_to_anchor=(0.5, -0.16), ncol=2,
                  fontsize=7, frameon=False)
    fig.suptitle(f"Figure 11: maximum deceleration maps ({mg['peak'].shape[1]}×"
                 f"{mg['peak'].shape[0]} and {gr['peak'].shape[1]}×{gr['peak'].shape[0]} drops "
                 f"over Table 5, reference drop H* = {num(base.drop_height_m)} m)", y=1.02)
    return ctx.save_fig(fig, "fig11_max_deceleration_maps.png")


def describe(ctx: Context, data: dict[str, Any], name: str) -> str:
    """The Discussion's statements against the maps (registered in ``ctx``), and the Markdown."""
    base, mg, gr, eff = data["base"], data["mg"], data["gr"], data["effects"]
    jg, im_, jk = data["lines"]
    mu_lock = data["friction_lock_mu"]
    s = ctx.settings
    lines_desc = {
        "mass_effect": f"along g = {num(mg['y'][jg])} m/s^2 (the highest gravity at which every "
                       "mass is feasible), lightest to heaviest mass",
        "gravity_effect": f"along m = {num(mg['x'][im_])} kg, lowest to highest feasible gravity",
        "friction_effect": f"along k_gd = {num(gr['x'][jk])} N/m, μ from 0 to the highest "
                           "feasible value",
        "stiffness_effect": f"along μ = {num(gr['y'][0])}, k_gd from 2000 to 8000 N/m",
    }
    reasons = {
        "mass_effect": (REASON_MODEL, "Constant drum force: ÿ_G ≈ F_c/(m/3 + m_l) - g falls with "
                        "m; the model's line is taken at the highest gravity where all masses are "
                        "feasible, the paper does not say at which gravity it measured."),
        "gravity_effect": (REASON_MODEL, "The drop height is fixed, so the touchdown energy grows "
                           "with g; in the model the leg's impact transient grows with the "
                           "touchdown speed and sets the peak (see Table 4)."),
        "friction_effect": (f"{REASON_PAPER}; {REASON_MODEL}",
                            "The model's friction is Coulomb, as the text says; Eq 24 writes it "
                            "viscous in form (-ẋ_P μ_gd), far weaker. With Coulomb friction the "
                            "moment of the ground force about the hinge at touchdown, "
                            "s F_n (cos θ₀ - μ |sin θ₀|), vanishes at μ = cos θ₀/|sin θ₀| = "
                            f"{num(mu_lock)} (θ₀ = {num(math.degrees(base.rest_angle_rad))}°): "
                            "towards the top of Table 5's range the foot hardly slides, the leg "
                            "hardly turns and the ground spring stops the lander."),
        "stiffness_effect": (REASON_MODEL, "The peak is the leg's impact on the ground spring, so "
                             "it grows with k_gd more than in the paper."),
    }
    eff_rows = []
    eff_cmp: dict[str, Comparison] = {}
    for k, e in eff.items():
        claim = PV.TEXT_CLAIMS[k]
        cat, why = reasons[k]
        c = ctx.compare("Figure 11 (Discussion)", k.replace("_", " "), float(claim["value"]),
                        e["effect"], "-", cat, why, lines_desc[k])
        eff_cmp[k] = c
        eff_rows.append([k.replace("_", " "), lines_desc[k], pct(c.paper), pct(c.model),
                         f"{num(e.get('peak_from'))} → {num(e.get('peak_to'))}",
                         "yes" if c.reproduced else "**no**", str(claim["text"])])
    counts = data["counts"]
    cm, cg = counts["mass_gravity"], counts["stiffness_friction"]
    return "\n".join([
        "## Figure 11: maximum deceleration maps",
        "",
        f"![Figure 11]({name})",
        "",
        f"Batched simulations over Table 5's domains ({cm['points']} drops for mass × gravity, "
        f"{cg['points']} for stiffness × friction; "
        f"{'coarse grids of --quick' if s.quick else 'Table 5 resolution'}), the reference drum "
        f"at the reference drop H* = {num(base.drop_height_m)} m, everything else as Table 2 "
        "(the drum keeps its design force). The paper sets to zero the points where the lander "
        "'compenetrates' the ground. The paper's springs have no end stop, so a leg driven past "
        "its stroke keeps turning until the chassis meets the ground; the model has an end stop "
        "that catches the leg first. The map therefore marks as not feasible (zero, grey) every "
        "point where the leg passed its full stroke (`bottomed_out`) or the chassis reached the "
        f"ground (`crashed`, hatched). Not feasible: {cm['infeasible']} of {cm['points']} "
        f"(chassis on the ground: {cm['crashed']}) and {cg['infeasible']} of {cg['points']} "
        f"(chassis on the ground: {cg['crashed']}).",
        "",
        "The Discussion's statements about the maps against the model's maps:",
        "",
        md_table(["effect", "measured", "paper", "model", "ÿ_G,max [m/s²]", "within 2 %",
                   "paper's words"], eff_rows),
        "",
        *[f"- **{k.replace('_', ' ')}** ({reasons[k][0]}): {reasons[k][1]}" for k in eff
          if not eff_cmp[k].reproduced],
        "",
    ])


def _long(d: dict[str, np.ndarray], xn: str, yn: str) -> list[dict[str, Any]]:
    return [{xn: float(x), yn: float(y), "peak_deceleration": float(d["peak"][j, i]),
             "peak_deceleration_as_plotted": 0.0 if d["infeasible"][j, i]
             else float(d["peak"][j, i]),
             "infeasible": bool(d["infeasible"][j, i]), "crashed": bool(d["crashed"][j, i]),
             "bottomed_out": bool(d["bottomed"][j, i]), "Y_d": float(d["Y_d"][j, i])}
            for j, y in enumerate(d["y"]) for i, x in enumerate(d["x"])]


def section(ctx: Context) -> None:
    data = compute(ctx)
    name = plot(ctx, data)
    text = describe(ctx, data, name)
    mg, gr, base = data["mg"], data["gr"], data["base"]
    ctx.save_csv("fig11_mass_gravity.csv", _long(mg, "lander_mass_kg", "gravity_m_s2"))
    ctx.save_csv("fig11_stiffness_friction.csv",
                 _long(gr, "ground_stiffness_N_per_m", "ground_friction"))
    counts, eff, mu_lock = data["counts"], data["effects"], data["friction_lock_mu"]
    ctx.data["fig11"] = {"file": name, "counts": counts, "effects": eff,
                         "grid_shapes": {"mass_gravity": list(mg["peak"].shape[::-1]),
                                         "stiffness_friction": list(gr["peak"].shape[::-1])},
                         "drop_height_m": base.drop_height_m, "friction_lock_mu": mu_lock,
                         "infeasible_means": "bottomed_out or crashed"}
    ctx.report["fig11"] = text
