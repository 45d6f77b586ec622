"""Policy rollouts: the environment's policies (passive baselines, heuristic controllers,
shipped agents) on five scenarios (time histories) and over the Table 5 grids (metric maps).

Every call into vrd_gym's policies layer goes through the adapter block at the top of this
module: :func:`rollout_policies` turns names into policies, :func:`run_landing` runs one landing,
:func:`map_landings` the landings of a batch of grid points (one task of a map on the run's
backend: this process, or Ray with ``--backend ray``). The rest of the section sees only
:class:`Landing` records.
"""

from __future__ import annotations

import importlib.util
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from vrd_gym.envs import EnvConfig
from vrd_gym.policies import Policy, load_agent, resolve_policies, rollout, shipped_agents

from . import style
from .context import Context
from .fig11 import grid
from .fit import reference
from .markdown import md_table, num

__all__ = [
    "AGENTS_DIR",
    "DEFAULT_ROLLOUT_POLICIES",
    "MAP_TASK_POINTS",
    "Landing",
    "compute",
    "describe",
    "map_landings",
    "plot",
    "rollout_policies",
    "run_landing",
    "section",
]

#: The rollouts section's policies when none is given (every shipped agent is added to them).
DEFAULT_ROLLOUT_POLICIES: tuple[str, ...] = (
    "passive-vrd", "passive-linear", "ratchet-at-inversion", "constant-force", "skyhook-ratchet",
)

#: Where the rollouts section looks for shipped agents (the repository's agents/pretrained).
AGENTS_DIR = Path(__file__).resolve().parents[2] / "agents" / "pretrained"

#: Seed of every rollout episode (nothing is drawn in them: the seed only fixes the env's reset).
ROLLOUT_SEED = 0

#: Grid points of one task of a rollouts map (one policy's landings, one after the other).
MAP_TASK_POINTS = 16

#: The last-step info entries kept for the rollouts' maps.
_MAP_KEYS = ("peak_over_best", "peak_deceleration", "rebound_height", "bottomed_out", "crashed",
             "settled", "episode_return")


# ========================================================== adapter to vrd_gym.policies ==
#: The function that runs the landings, as the report names it.
ROLLOUT_API = "vrd_gym.policies.rollout"


@dataclass(frozen=True)
class Landing:
    """One landing: the last step's info and, when recorded, its per-step history (1-D arrays
    ``t`` [s since touchdown], ``acc`` [m/s^2], ``theta`` [rad], ``damping`` [N m s/rad],
    ``ratchet`` (0/1), NaN after the episode's end)."""

    info: dict[str, Any]
    history: dict[str, np.ndarray] | None = None


def run_landing(policy: Policy, env_kwargs: dict[str, Any], record: bool = False) -> Landing:
    """One landing of ``policy`` in the environment configured by ``env_kwargs`` (every rollout
    is deterministic: nothing drawn, no sensor noise)."""
    batch = rollout(policy, EnvConfig(**env_kwargs), seed=ROLLOUT_SEED, record=record)
    history = None if batch.histories is None else {
        k: v[:, 0] for k, v in batch.histories.items()}
    return Landing(batch.infos[0], history)


def map_landings(policy: Policy, xname: str, yname: str,
                 points: Sequence[tuple[float, float]]) -> list[dict[str, Any]]:
    """The last-step infos of one landing of ``policy`` at each grid point ``(x, y)`` (the
    environment's domain fixes both parameters): one task of a map."""
    return [run_landing(policy, {"domain": {xname: float(x), yname: float(y)}}).info
            for x, y in points]


def rollout_policies(spec: str | Sequence[str] | None = None) -> tuple[list[Policy], list[str]]:
    """The rollouts section's policies and notes on what was skipped.

    ``spec`` (names as :func:`vrd_gym.policies.resolve_policies` takes them, with the shipped
    agents of :data:`AGENTS_DIR`) must resolve entirely; ValueError otherwise. None is
    :data:`DEFAULT_ROLLOUT_POLICIES` plus every shipped agent that loads: an agent is skipped,
    with a note, when stable-baselines3 is missing or its files do not load.
    """
    if spec is not None:
        try:
            return resolve_policies(spec, AGENTS_DIR), []
        except (ValueError, ImportError) as exc:
            raise ValueError(f"--policies: {exc}") from None
    policies = resolve_policies(DEFAULT_ROLLOUT_POLICIES, None)
    agents = shipped_agents(AGENTS_DIR)
    if not agents:
        return policies, ["no shipped agent found in agents/pretrained"]
    if importlib.util.find_spec("stable_baselines3") is None:
        return policies, [f"shipped agents skipped ({', '.join(agents)}): stable-baselines3 is "
                          "not installed"]
    notes = []
    for name, path in agents.items():
        try:
            policies.append(load_agent(path, name))
        except Exception as exc:  # noqa: BLE001 - a broken agent must not stop the reproduction
            notes.append(f"agent {name} skipped: {type(exc).__name__}: {exc}")
    return policies, notes


# ============================================================================= compute ==
def _rollout_scenarios(ref: dict[str, Any]) -> list[tuple[str, dict[str, Any]]]:
    """The time-history scenarios: a title and the environment arguments of each."""
    return [
        ("nominal drop (Table 2, H = 0.5 m)", {}),
        (f"reference drop, H* = {ref['H_star']:.3f} m",
         {"domain": {"drop_height_m": float(ref["H_star"])}}),
        ("Mars gravity", {"domain": {"gravity_m_s2": "mars"}}),
        ("heavy lander, m = 1.4 kg", {"domain": {"lander_mass_kg": 1.4}}),
        ("stiff rough ground, k = 8000 N/m, μ = 0.4",  # below the friction lock (0.577)
         {"domain": {"ground_stiffness_N_per_m": 8000.0, "ground_friction": 0.4}}),
    ]


def _rollout_maps(ctx: Context, policies: Sequence[Policy], xname: str, yname: str,
                  xs: np.ndarray, ys: np.ndarray,
                  advance: Callable[..., None]) -> dict[str, dict[str, np.ndarray]]:
    """One landing per grid point and policy (the domain fixes both parameters), in tasks of
    :data:`MAP_TASK_POINTS` points on the run's backend; arrays (len(ys), len(xs)) per
    policy."""
    points = [(float(x), float(y)) for y in ys for x in xs]
    chunks = [points[i:i + MAP_TASK_POINTS] for i in range(0, len(points), MAP_TASK_POINTS)]
    tasks = [(pol, xname, yname, c) for pol in policies for c in chunks]
    shown = [0]

    def progress(done: int, total: int) -> None:
        n = round(done / total * len(points) * len(policies))  # about: the tasks' order
        advance(n - shown[0])
        shown[0] = n

    infos = ctx.backend.map(map_landings, tasks, progress=progress)
    shp = (len(ys), len(xs))
    out = {}
    for i, pol in enumerate(policies):
        mine = [info for part in infos[i * len(chunks):(i + 1) * len(chunks)] for info in part]
        out[pol.name] = {k: np.array([float(m[k]) for m in mine]).reshape(shp)
                         for k in _MAP_KEYS}
    return out


def _safe_description(text: str) -> str:
    return text.replace(str(AGENTS_DIR.parents[1]) + "/", "")


#: The two maps: name, title, x and y parameters, x and y axis labels.
GRIDS: tuple[tuple[str, str, str, str, str, str], ...] = (
    ("mass_gravity", "the Table 5 lander mass × gravity", "lander_mass_kg", "gravity_m_s2",
     "lander mass m [kg]", "gravity g [m/s²]"),
    ("stiffness_friction", "the Table 5 ground stiffness × friction", "ground_stiffness_N_per_m",
     "ground_friction", "ground stiffness k_gd [N/m]", "ground friction μ_gd [-]"),
)


def _mean_ok(d: dict[str, np.ndarray], key: str) -> float:
    v = d[key][d["crashed"] == 0]
    return float(v.mean()) if v.size else math.nan


def compute(ctx: Context) -> dict[str, Any]:
    """Every policy on every scenario (recorded) and at every point of both grids."""
    ref = reference(ctx)
    s = ctx.settings
    policies = ctx.policies
    names = [p.name for p in policies]
    scen = _rollout_scenarios(ref)
    runs: dict[tuple[str, str], Landing] = {}
    with ctx.progress.task("rollouts: time histories", len(scen) * len(policies)) as adv:
        for sname, kwargs in scen:
            for pol in policies:
                runs[(sname, pol.name)] = run_landing(pol, kwargs, record=True)
                adv()
    summary = []
    for sname, _ in scen:
        for pname in names:
            m = runs[(sname, pname)].info
            summary.append({"scenario": sname, "policy": pname,
                            **{k: m[k] for k in ("peak_deceleration", "best_possible_deceleration",
                                                 "peak_over_best", "rebound_height",
                                                 "bottomed_out", "crashed", "settled",
                                                 "duration", "episode_return")}})
    shapes = {"mass_gravity": s.rollout_mass_gravity_shape,
              "stiffness_friction": s.rollout_ground_shape}
    maps: dict[str, Any] = {}
    for gname, _, xn, yn, _, _ in GRIDS:
        shape = shapes[gname]
        xs, ys = grid(xn, shape[0]), grid(yn, shape[1])
        with ctx.progress.task(f"rollouts: maps over {gname}",
                               len(xs) * len(ys) * len(policies)) as adv:
            res = _rollout_maps(ctx, policies, xn, yn, xs, ys, adv)
        maps[gname] = {"xs": xs, "ys": ys, "res": res, "summary": {
            "shape": [len(xs), len(ys)], "x": xn, "y": yn,
            "policies": {p: {"mean_peak_over_best": _mean_ok(d, "peak_over_best"),
                             "mean_rebound_height": _mean_ok(d, "rebound_height"),
                             "mean_return": float(d["episode_return"].mean()),
                             "bottomed_out": int(d["bottomed_out"].sum()),
                             "crashed": int(d["crashed"].sum())} for p, d in res.items()},
        }}
    return {"names": names, "scenarios": scen, "runs": runs, "summary": summary, "maps": maps}


# ================================================================================ plot ==
def _plot_time_histories(ctx: Context, scen: list[tuple[str, dict[str, Any]]],
                         runs: dict[tuple[str, str], Landing], names: list[str]) -> str:
    plt = style.pyplot()
    import matplotlib as mpl  # noqa: PLC0415 - optional, imported with pyplot (see style)

    window = ctx.settings.rollout_history_duration_s
    n = len(scen)
    fig, axes = plt.subplots(4, n, figsize=(3.1 * n, 9.2), sharex=True, sharey="row",
                             squeeze=False, layout="constrained")
    colors = mpl.colormaps["tab10"]
    bests = [runs[(sname, names[0])].info["best_possible_deceleration"] for sname, _ in scen]
    top_acc = 5.0 * max(bests)  # the axis' top: the first milliseconds' leg strike goes far above
    for j, (sname, _) in enumerate(scen):
        off_scale = []
        for i_pol, pname in enumerate(names):
            h = runs[(sname, pname)].history
            if h is None:  # the time histories are recorded
                raise RuntimeError(f"{sname}/{pname}: no time history recorded")
            keep = np.isfinite(h["t"]) & (h["t"] <= window + 1e-9)
            t = h["t"][keep]
            col = colors(i_pol % 10)
            ls = "-" if i_pol < 10 else "--"
            axes[0, j].plot(t, h["acc"][keep], color=col, lw=0.9, ls=ls, label=pname)
            axes[1, j].plot(t, np.degrees(h["theta"][keep]), color=col, lw=1.1, ls=ls)
            axes[2, j].step(t, h["damping"][keep], where="post", color=col, lw=1.1, ls=ls)
            axes[3, j].step(t, h["ratchet"][keep] + 0.03 * i_pol, where="post", color=col,
                            lw=1.1, ls=ls)
            peak = float(np.nanmax(np.abs(h["acc"][keep]))) if keep.any() else 0.0
            if peak > top_acc:
                off_scale.append(peak)
        axes[0, j].axhline(bests[j], color="red", lw=1.2, ls="--",
                           label="best possible deceleration v²/(2Y_avail)" if j == 0 else None)
        if off_scale:
            axes[0, j].text(0.98, 0.96, f"off scale: |ÿ_G| up to {max(off_scale):.0f} m/s²",
                            transform=axes[0, j].transAxes, ha="right", va="top", fontsize=7.5,
                            bbox={"facecolor": "white", "alpha": 0.8, "lw": 0})
        axes[0, j].set_title(sname)
        axes[3, j].set_xlabel("time since touchdown [s]")
        axes[3, j].set_xlim(0.0, window)
    axes[0, 0].set_ylim(-0.4 * top_acc, top_acc)
    axes[0, 0].set_ylabel("deceleration ÿ_G [m/s²]\n(chassis, up > 0)")
    axes[1, 0].set_ylabel("leg angle θ [deg]\n(to the horizontal)")
    axes[2, 0].set_ylabel("hinge damping\nin force [N m s/rad]")
    axes[3, 0].set_ylabel("ratchet engaged [0/1]\n(offset per policy)")
    axes[3, 0].set_yticks([0, 1])
    handles, labels = axes[0, 0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", ncol=min(len(labels), 5),
               fontsize=8.5, frameon=False)
    fig.suptitle("Rollouts of the environment's policies: time histories (one landing each)")
    return ctx.save_fig(fig, "rollouts_time_histories.png")


def _plot_maps(ctx: Context, gname: str, title: str, xs: np.ndarray, ys: np.ndarray,
                xlabel: str, ylabel: str, res: dict[str, dict[str, np.ndarray]]) -> str:
    plt = style.pyplot()
    import matplotlib as mpl  # noqa: PLC0415 - optional, imported with pyplot (see style)
    from matplotlib.colors import LogNorm, Normalize  # noqa: PLC0415
    from matplotlib.patches import Rectangle  # noqa: PLC0415

    def edges(c: np.ndarray) -> np.ndarray:  # cell edges of the "nearest" shading
        mid = 0.5 * (c[1:] + c[:-1])
        return np.concatenate([[2 * c[0] - mid[0]], mid, [2 * c[-1] - mid[-1]]])

    xe, ye = edges(xs), edges(ys)

    names = list(res)
    metrics = (("peak_over_best", "peak deceleration / best possible [-]"),
               ("rebound_height", "rebound height [m]"))
    fig, axes = plt.subplots(len(names), 2, figsize=(9.4, 2.5 * len(names) + 1.4),
                             squeeze=False, sharex=True, sharey=True, layout="constrained")
    cmap = mpl.colormaps["viridis"].copy()
    cmap.set_bad("lightgrey")
    for jj, (metric, label) in enumerate(metrics):
        vals = {p: np.where(d["crashed"] > 0, np.nan, d[metric]) for p, d in res.items()}
        finite = np.concatenate([v[np.isfinite(v)] for v in vals.values()] + [np.zeros(0)])
        if metric == "peak_over_best":
            lo = float(finite.min()) if finite.size else 1.0
            hi = float(finite.max()) if finite.size else 10.0
            norm = LogNorm(max(lo, 1e-3), max(hi, 1.01 * max(lo, 1e-3)))
        else:
            hi = float(finite.max()) if finite.size else 1.0
            norm = Normalize(0.0, hi if hi > 0 else 1.0)
        im = None
        for i, pname in enumerate(names):
            ax = axes[i, jj]
            im = ax.pcolormesh(xs, ys, vals[pname], cmap=cmap, norm=norm, shading="nearest")
            for j2, i2 in zip(*np.nonzero(res[pname]["bottomed_out"]), strict=True):
                ax.add_patch(Rectangle((xe[i2], ye[j2]), xe[i2 + 1] - xe[i2], ye[j2 + 1] - ye[j2],
                                       facecolor="none", edgecolor="black", hatch="///", lw=0.0))
            ax.set_title(f"{pname}: {label.split(' [')[0]}")
            ax.grid(False)
            if i == len(names) - 1:
                ax.set_xlabel(xlabel)
            if jj == 0:
                ax.set_ylabel(ylabel)
        cb = fig.colorbar(im, ax=axes[:, jj], location="bottom", shrink=0.85, aspect=35,
                          label=label, pad=0.01)
        if metric == "peak_over_best":
            ticks = [t for t in (1, 1.5, 2, 3, 5, 7, 10, 15, 20, 30, 50, 100)
                     if norm.vmin <= t <= norm.vmax]
            cb.set_ticks(ticks, labels=[f"{t:g}" for t in ticks])
            cb.minorticks_off()
    fig.suptitle(f"Rollouts over {title} ({len(xs)} × {len(ys)} grid, H = 0.5 m, one landing "
                 "per point)\ngrey: the chassis reaches the ground; hatched: the leg passes its "
                 "full stroke (bottomed out); shared colour scales")
    return ctx.save_fig(fig, f"rollouts_maps_{gname}.png")

def plot(ctx: Context, data: dict[str, Any]) -> list[str]:
    """The time-history figure and one map figure per grid."""
    files = [_plot_time_histories(ctx, data["scenarios"], data["runs"], data["names"])]
    for gname, title, _, _, xl, yl in GRIDS:
        g = data["maps"][gname]
        files.append(_plot_maps(ctx, gname, title, g["xs"], g["ys"], xl, yl, g["res"]))
    return files


# ============================================================================ describe ==
def describe(ctx: Context, data: dict[str, Any], files: list[str]) -> str:
    policies, scen, summary = ctx.policies, data["scenarios"], data["summary"]
    map_data = {g: m["summary"] for g, m in data["maps"].items()}
    n_map = sum(v["shape"][0] * v["shape"][1] for v in map_data.values())
    f_hist, map_files = files[0], files[1:]
    pol_rows = [[f"`{p.name}`", p.kind, _safe_description(p.description)] for p in policies]
    sum_rows = [[r["scenario"], r["policy"], num(r["peak_deceleration"]),
                 num(r["peak_over_best"], 3), num(r["rebound_height"]),
                 "yes" if r["bottomed_out"] else "no", "yes" if r["crashed"] else "no",
                 "yes" if r["settled"] else "no", num(r["episode_return"], 3)] for r in summary]
    map_rows = [[g, p, num(v["mean_peak_over_best"], 3), num(v["mean_rebound_height"]),
                 num(v["mean_return"], 3), f"{v['bottomed_out']} / {d['shape'][0] * d['shape'][1]}",
                 f"{v['crashed']} / {d['shape'][0] * d['shape'][1]}"]
                for g, d in map_data.items() for p, v in d["policies"].items()]
    (mx, my), (kx, ky) = (map_data[g]["shape"] for g in ("mass_gravity", "stiffness_friction"))
    notes = [f"Skipped: {n}." for n in ctx.policy_notes]
    return "\n".join([
        "## Policy rollouts",
        "",
        f"{len(policies)} policies of the environment (`vrd_gym/VRDLander-v0`), run with "
        f"`{ROLLOUT_API}` on the vector environment at its own control and "
        "integrator steps (an agent's own training settings where its run sets them). Every "
        "rollout is deterministic (nothing drawn, no sensor noise), so each case is one landing "
        f"(seed {ROLLOUT_SEED}); an episode ends when the lander settles or at the 1.5 s limit. "
        f"Time histories: {len(scen)} scenarios (Table 2 at H = 0.5 m but for what each names) × "
        f"{len(policies)} policies = {len(scen) * len(policies)} landings. Maps: the Table 5 "
        "ranges of lander mass × gravity "
        f"on a {mx} × {my} grid and of ground stiffness × friction on a {kx} × {ky} grid (the "
        "other parameters at Table 2, H = 0.5 m; the environment's domain fixes each point's "
        f"two values), one landing per point and policy: {n_map * len(policies)} landings. "
        "Policies: `--policies` (default: "
        + ", ".join(f"`{n}`" for n in DEFAULT_ROLLOUT_POLICIES) + " and every shipped agent).",
        "",
        *([" ".join(notes), ""] if notes else []),
        md_table(["policy", "kind", "description"], pol_rows),
        "",
        f"![rollouts]({f_hist})",
        "",
        md_table(["scenario", "policy", "ÿ_G,max [m/s²]", "peak / best possible", "rebound [m]",
                   "bottomed out", "penetration", "settled", "return"], sum_rows),
        "",
        *[f"![rollout maps]({f})\n" for f in map_files],
        "Map means (peak / best possible and rebound over the points where the chassis does not "
        "reach the ground; return over every point):",
        "",
        md_table(["grid", "policy", "mean peak / best", "mean rebound [m]", "mean return",
                   "bottomed out", "penetration"], map_rows),
        "",
    ])


# ============================================================================= section ==
def _map_rows(gname: str, g: dict[str, Any]) -> list[dict[str, Any]]:
    xn, yn = g["summary"]["x"], g["summary"]["y"]
    rows = []
    for pname, d in g["res"].items():
        for j2, y in enumerate(g["ys"]):
            for i2, x in enumerate(g["xs"]):
                rows.append({"policy": pname, xn: float(x), yn: float(y),
                             **{k: (bool(d[k][j2, i2]) if k in ("bottomed_out", "crashed",
                                                                 "settled")
                                    else float(d[k][j2, i2])) for k in _MAP_KEYS}})
    return rows


def section(ctx: Context) -> None:
    data = compute(ctx)
    files = plot(ctx, data)
    ctx.save_csv("rollouts_summary.csv", data["summary"])
    for gname, g in data["maps"].items():
        ctx.save_csv(f"rollouts_maps_{gname}.csv", _map_rows(gname, g))
    map_data = {g: m["summary"] for g, m in data["maps"].items()}
    n_map = sum(v["shape"][0] * v["shape"][1] for v in map_data.values())
    n_pol = len(ctx.policies)
    ctx.data["rollouts"] = {"policies": data["names"], "notes": list(ctx.policy_notes),
                            "scenarios": [sname for sname, _ in data["scenarios"]],
                            "summary": data["summary"], "maps": map_data,
                            "episodes": (len(data["scenarios"]) + n_map) * n_pol,
                            "files": files}
    ctx.report["rollouts"] = describe(ctx, data, files)
