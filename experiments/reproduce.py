"""Reproduce the paper's physics results side by side with the paper.

Seriani, "A New Mechanism for Soft Landing in Robotic Space Exploration": Table 2 (the reference
design), Table 4 (the iso-energetic comparison of the springs, Eqs 34-36), Figures 6, 8, 9, 10,
11 and 12, and the design optimisation of Eqs 31-33. A further section (``rollouts``) runs the
environment's policies (passive baselines, heuristic controllers, shipped agents) with
:func:`vrd_gym.evaluation.run_episodes` and draws their time histories and metric maps over the
Table 5 grids.

Run::

    python -m experiments.reproduce                    # everything, into results/reproduction
    python -m experiments.reproduce --quick            # a coarse version in well under a minute
    python -m experiments.reproduce --only table4,fig11 --out some/dir
    python -m experiments.reproduce --json             # one JSON object on stdout
    python -m experiments.reproduce --sample-figures docs/figures   # the README's figures

Outputs (in ``--out``): PNG figures, CSV tables, ``REPORT.md`` (every number of the model beside
the paper's, with the deviation and, for each number that does not reproduce, the reason) and
``results.json`` (what ``--json`` prints). The paper's printed values come from
:mod:`experiments.paper_values`; nothing is fitted to them. The only fits are the paper's own
(Eqs 35-36: lambda_1 and the drop height of every configuration, so that its E_d and Y_d equal
the reference's).

Policies for the ``rollouts`` section are :class:`vrd_gym.baselines.Policy` objects acting on the
environment's observations, named as :func:`vrd_gym.evaluation.resolve_policies` takes them:
``--policies passive-vrd,skyhook-ratchet,ppo`` (baselines, heuristics, shipped agents of
``agents/pretrained``, model files, the groups ``all``, ``baselines``, ``heuristics``,
``agents``) or a policy of your own as ``module:attribute`` (a Policy or a zero-argument factory
of one). By default: :data:`DEFAULT_ROLLOUT_POLICIES` and every shipped agent (skipped, with a
note in the report, if stable-baselines3 or the agent files are missing).
"""

from __future__ import annotations

import argparse
import csv
import importlib.util
import json
import math
import shutil
import sys
import time
from collections.abc import Callable, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from scipy import optimize

from vrd_gym.baselines import Policy
from vrd_gym.evaluation import load_agent, resolve_policies, run_episodes, shipped_agents
from vrd_gym.jsonsafe import json_safe
from vrd_gym.params import LanderParams
from vrd_gym.physics import kernel as K
from vrd_gym.physics.model import TableSet, pack
from vrd_gym.physics.synthesis import synthesize
from vrd_gym.simulation import DEFAULT_SIM_DT, simulate_batch, simulate_drop

from . import paper_values as PV

__all__ = [
    "DEFAULT_ROLLOUT_POLICIES",
    "SECTIONS",
    "Settings",
    "main",
    "rollout_policies",
    "run",
]

#: Sections in the order they run; ``--only`` picks a subset.
SECTIONS: tuple[str, ...] = (
    "table2",
    "table4",
    "fig6",
    "fig8",
    "fig9",
    "fig10",
    "fig11",
    "fig12",
    "optimisation",
    "rollouts",
)

#: Relative deviation under which a number counts as reproduced.
TOLERANCE = 0.02

#: Figures copied by ``--sample-figures`` (the README's sample).
SAMPLE_FIGURES = (
    "fig6_vrd_profile.png",
    "fig10_energy_time_histories.png",
    "fig11_max_deceleration_maps.png",
    "fig12_leg_mass_series.png",
)

REASON_PAPER = "inconsistency of the paper"
REASON_UNSTATED = "unstated parameter"
REASON_MODEL = "real difference of the model"


# ============================================================================ settings ==
@dataclass(frozen=True)
class Settings:
    """Resolution of one run. ``Settings.full()`` is the reproduction, ``quick()`` a coarse one."""

    quick: bool
    sim_dt: float
    fit_duration_s: float  # the fits only need the run up to the inversion point
    table_duration_s: float  # Table 4 rows (rebound included)
    history_duration_s: float  # Figures 9, 10, 12
    map_duration_s: float  # Figure 11
    mass_gravity_shape: tuple[int, int]  # (n_m, n_g) of Figure 11a
    ground_shape: tuple[int, int]  # (n_k, n_mu) of Figure 11b
    chunk: int
    de_popsize: int
    de_maxiter: int
    seed: int
    rollout_history_duration_s: float  # time window of the rollouts' time-history figure
    rollout_mass_gravity_shape: tuple[int, int]  # (n_m, n_g) of the rollouts' maps
    rollout_ground_shape: tuple[int, int]  # (n_k, n_mu) of the rollouts' maps

    @staticmethod
    def table5_shapes() -> tuple[tuple[int, int], tuple[int, int]]:
        """Table 5's grid sizes (see :data:`experiments.paper_values.TABLE5_POINTS`)."""
        n = PV.TABLE5_POINTS
        for k, (lo, hi, inc) in PV.TABLE5.items():  # each count reproduces the printed increment
            assert abs((hi - lo) / (n[k] - 1) - inc) < 0.5 * 10 ** math.floor(math.log10(inc) - 1)
        return ((n["lander_mass_kg"], n["gravity_m_s2"]),
                (n["ground_stiffness_N_per_m"], n["ground_friction"]))

    @classmethod
    def full(cls, seed: int = 1) -> "Settings":
        mg, gr = cls.table5_shapes()
        return cls(
            quick=False, sim_dt=DEFAULT_SIM_DT, fit_duration_s=0.4, table_duration_s=1.0,
            history_duration_s=0.3, map_duration_s=0.4, mass_gravity_shape=mg, ground_shape=gr,
            chunk=4096, de_popsize=10, de_maxiter=40, seed=seed,
            rollout_history_duration_s=0.5, rollout_mass_gravity_shape=(15, 12),
            rollout_ground_shape=(12, 12),
        )

    @classmethod
    def coarse(cls, seed: int = 1) -> "Settings":
        return cls(
            quick=True, sim_dt=1e-4, fit_duration_s=0.3, table_duration_s=0.8,
            history_duration_s=0.25, map_duration_s=0.3, mass_gravity_shape=(16, 10),
            ground_shape=(10, 10), chunk=4096, de_popsize=4, de_maxiter=3, seed=seed,
            rollout_history_duration_s=0.4, rollout_mass_gravity_shape=(5, 4),
            rollout_ground_shape=(4, 4),
        )


# ============================================================================ progress ==
class _Progress:
    """A rich progress bar on stderr (or nothing when quiet)."""

    def __init__(self, enabled: bool):
        self._progress = None
        if enabled:
            from rich.console import Console
            from rich.progress import (BarColumn, MofNCompleteColumn, Progress, TextColumn,
                                       TimeElapsedColumn, TimeRemainingColumn)

            self._progress = Progress(
                TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(),
                TimeElapsedColumn(), TimeRemainingColumn(),
                console=Console(stderr=True), transient=False,
            )

    def __enter__(self) -> "_Progress":
        if self._progress is not None:
            self._progress.start()
        return self

    def __exit__(self, *exc: object) -> None:
        if self._progress is not None:
            self._progress.stop()

    @contextmanager
    def task(self, description: str, total: float):
        if self._progress is None:
            yield lambda n=1: None
            return
        tid = self._progress.add_task(description, total=total)

        def advance(n: float = 1) -> None:
            self._progress.advance(tid, n)

        try:
            yield advance
        finally:
            self._progress.update(tid, completed=total)


# ============================================================================= helpers ==
def _num(x: Any, digits: int = 4) -> str:
    """A number for the report: significant digits, '—' for missing."""
    if x is None:
        return "—"
    if isinstance(x, (bool, np.bool_)):
        return "yes" if x else "no"
    x = float(x)
    if not math.isfinite(x):
        return "—"
    if x == 0.0:
        return "0"
    mag = math.floor(math.log10(abs(x)))
    if -3 <= mag < 6:
        decimals = max(0, digits - 1 - mag)
        return f"{x:.{decimals}f}"
    return f"{x:.{digits - 1}e}"


def _pct(x: Any, digits: int = 2, sign: bool = True) -> str:
    if x is None or not math.isfinite(float(x)):
        return "—"
    return f"{100.0 * float(x):{'+' if sign else ''}.{digits}f} %"


def _dev(model: float | None, paper: float | None) -> float:
    """Relative deviation (model - paper) / |paper|; nan where undefined."""
    if model is None or paper is None:
        return math.nan
    model, paper = float(model), float(paper)
    if not (math.isfinite(model) and math.isfinite(paper)) or paper == 0.0:
        return math.nan
    return (model - paper) / abs(paper)


def _md_table(headers: Sequence[str], rows: Sequence[Sequence[Any]]) -> str:
    def cell(v: Any) -> str:
        return str(v).replace("|", "\\|").replace("\n", " ")

    out = ["| " + " | ".join(cell(h) for h in headers) + " |",
           "|" + "|".join("---" for _ in headers) + "|"]
    out += ["| " + " | ".join(cell(v) for v in r) + " |" for r in rows]
    return "\n".join(out)


def _write_csv(path: Path, rows: Sequence[dict[str, Any]]) -> None:
    if not rows:
        path.write_text("")
        return
    keys: list[str] = []
    for r in rows:
        keys += [k for k in r if k not in keys]
    with path.open("w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=keys)
        w.writeheader()
        for r in rows:
            w.writerow({k: ("" if r.get(k) is None else r.get(k)) for k in keys})


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    plt.rcParams.update({
        "font.size": 9, "axes.titlesize": 9, "axes.labelsize": 9, "legend.fontsize": 7.5,
        "xtick.labelsize": 8, "ytick.labelsize": 8, "axes.grid": True, "grid.alpha": 0.3,
        "figure.dpi": 100, "savefig.dpi": 150, "savefig.bbox": "tight",
    })
    return plt


# ============================================================================= context ==
@dataclass
class Comparison:
    """One number of the paper beside the model's."""

    where: str
    quantity: str
    paper: float | None
    model: float | None
    unit: str = ""
    reason_category: str = ""
    reason: str = ""
    note: str = ""

    @property
    def deviation(self) -> float:
        return _dev(self.model, self.paper)

    @property
    def reproduced(self) -> bool:
        d = self.deviation
        return bool(math.isfinite(d) and abs(d) <= TOLERANCE)

    def row(self) -> dict[str, Any]:
        return {
            "where": self.where, "quantity": self.quantity, "unit": self.unit,
            "paper": self.paper, "model": self.model, "deviation": self.deviation,
            "within_2_percent": self.reproduced,
            "reason_category": "" if self.reproduced else self.reason_category,
            "reason": "" if self.reproduced else self.reason, "note": self.note,
        }


@dataclass
class Context:
    settings: Settings
    out: Path
    progress: _Progress
    policies: list[Policy] = field(default_factory=list)  # the rollouts section's
    policy_notes: list[str] = field(default_factory=list)  # agents skipped, and why
    report: dict[str, str] = field(default_factory=dict)
    data: dict[str, Any] = field(default_factory=dict)
    comparisons: list[Comparison] = field(default_factory=list)
    files: list[str] = field(default_factory=list)
    timings: dict[str, float] = field(default_factory=dict)
    _cache: dict[str, Any] = field(default_factory=dict)

    def compare(self, *args: Any, **kwargs: Any) -> Comparison:
        c = Comparison(*args, **kwargs)
        self.comparisons.append(c)
        return c

    def save_fig(self, fig: Any, name: str) -> str:
        path = self.out / name
        fig.savefig(path)
        import matplotlib.pyplot as plt

        plt.close(fig)
        self.files.append(name)
        return name

    def save_csv(self, name: str, rows: Sequence[dict[str, Any]]) -> str:
        _write_csv(self.out / name, rows)
        self.files.append(name)
        return name

    # -- simulations ------------------------------------------------------------------------
    def metrics(self, params: Sequence[LanderParams], duration_s: float,
                advance: Callable | None = None) -> list:
        """simulate_batch in chunks (one compiled call per chunk)."""
        out: list = []
        chunk = self.settings.chunk
        for i in range(0, len(params), chunk):
            part = list(params[i:i + chunk])
            out += simulate_batch(part, sim_dt=self.settings.sim_dt, duration_s=duration_s)
            if advance is not None:
                advance(len(part))
        return out

    def one(self, p: LanderParams, duration_s: float | None = None):
        d = self.settings.fit_duration_s if duration_s is None else duration_s
        return simulate_batch([p], sim_dt=self.settings.sim_dt, duration_s=d)[0]


# ========================================================= reference and Table 4 fits ==
BASE = LanderParams()  # Table 2


def _bracket_drop(ctx: Context, base: LanderParams, target_y: float) -> tuple[float, float]:
    lo, hi = 0.02, max(base.drop_height_m, 0.1)
    while ctx.one(base.replace(drop_height_m=hi)).Y_d < target_y:
        hi *= 1.6
        if hi > 20.0:
            raise RuntimeError("no drop height makes the reference use its design stroke")
    return lo, hi


def _drop_for_stroke(ctx: Context, base: LanderParams, target_y: float) -> tuple[float, float]:
    """The drop height at which ``base`` uses exactly ``target_y`` of chassis travel."""
    lo, hi = _bracket_drop(ctx, base, target_y)
    h = optimize.brentq(lambda x: ctx.one(base.replace(drop_height_m=x)).Y_d - target_y,
                        lo, hi, xtol=1e-15, rtol=1e-15, maxiter=200)
    y = ctx.one(base.replace(drop_height_m=h)).Y_d
    return h, abs(y - target_y) / target_y


def reference(ctx: Context) -> dict[str, Any]:
    """The VRD reference: the synthesised Table 2 drum, damped, at the drop height for which it
    uses exactly its design stroke; its E_d is E_d* of Eq 36."""
    if "reference" in ctx._cache:
        return ctx._cache["reference"]
    y_star = BASE.stroke_m
    with ctx.progress.task("reference drop height (Y_d = Y_d*)", 1) as adv:
        h_star, err = _drop_for_stroke(ctx, BASE, y_star)
        adv()
    p_ref = BASE.replace(drop_height_m=h_star)
    m_ref = ctx.one(p_ref, ctx.settings.table_duration_s)
    m_table2 = ctx.one(BASE, ctx.settings.table_duration_s)  # Table 2's own drop, H = 0.5 m
    ref = {
        "params": p_ref, "metrics": m_ref, "H_star": h_star, "Y_d_star": y_star,
        "E_d_star": m_ref.E_d, "fit_error": err, "table2_drop_metrics": m_table2,
        "design": synthesize(BASE),
    }
    ctx._cache["reference"] = ref
    return ref


@dataclass
class RowSpec:
    key: str
    config: str
    label: str
    damped: bool
    spring_model: str
    leg_mass_factor: float
    lambda1_name: str  # as reported (k_p, M_0)
    fit_field: str  # the LanderParams field fitted as lambda_1
    base: LanderParams
    lambda1_guess: float
    fitted: bool = True
    paper_key: str | None = None

    def make(self, lam: float, h: float) -> LanderParams:
        return self.base.replace(**{self.fit_field: float(lam), "drop_height_m": float(h)})

    def lambda1_reported(self, p: LanderParams) -> float:
        if self.fit_field == "design_foot_force_N":
            return synthesize(p).preload_torque_Nm  # the drum's M_0: its torque at touchdown
        return float(getattr(p, self.fit_field))


def _leg_mass_base(factor: float) -> LanderParams:
    """m_l = factor m_l,ref with the per-leg total m/3 + m_l of the reference held constant."""
    ml = factor * BASE.leg_mass_kg
    return BASE.replace(leg_mass_kg=ml, lander_mass_kg=3.0 * (BASE.total_mass_per_leg_kg - ml))


def _row_specs(ref: dict[str, Any], *, eq27: bool) -> list[RowSpec]:
    """The rows of Table 4 (synthesised drum), or the Eq 27 variant of its VRD rows."""
    e_star = ref["E_d_star"]
    dbeta = BASE.stroke_angle_rad
    fc = BASE.design_foot_force_N
    design = ref["design"]
    specs: list[RowSpec] = []
    if not eq27:
        for damped in (True, False):
            tag = "damped" if damped else "undamped"
            b = BASE.replace(damped=damped)
            # initial guesses from the energy the spring must hold over the stroke (no paper value)
            specs += [
                RowSpec(f"linear-{tag}", "linear", "Linear no-preload", damped, "linear", 1.0,
                        "k_p", "spring_rate_Nm_per_rad", b.replace(spring_model="linear"),
                        2.0 * e_star / dbeta**2, paper_key=f"linear-{tag}"),
                RowSpec(f"zero-stiffness-{tag}", "preloaded-zero-stiffness",
                        "Linear prel. (k_p = 0)", damped, "preloaded-zero-stiffness", 1.0, "M_0",
                        "spring_preload_Nm", b.replace(spring_model="preloaded-zero-stiffness"),
                        e_star / dbeta, paper_key=f"zero-stiffness-{tag}"),
                RowSpec(f"preloaded-{tag}", "preloaded", "Linear preloaded", damped, "preloaded",
                        1.0, "k_p", "spring_rate_Nm_per_rad",
                        b.replace(spring_model="preloaded", spring_preload_Nm=1.0),
                        max(2.0 * (e_star - 1.0 * dbeta) / dbeta**2, 0.1),
                        paper_key=f"preloaded-{tag}"),
                RowSpec(f"vrd-{tag}", "vrd", "VRD system (ref.)", damped, "vrd", 1.0, "M_0",
                        "design_foot_force_N", b, fc, fitted=not damped,
                        paper_key=f"vrd-{tag}"),
            ]
        for f in (0.5, 0.2, 0.1):
            specs.append(RowSpec(f"vrd-leg-{f}", f"vrd (m_l = {f} m_l,ref)",
                                 f"VRD (m_l = {f} m_l,ref)", True, "vrd", f, "M_0",
                                 "design_foot_force_N", _leg_mass_base(f), fc,
                                 paper_key=f"vrd-leg-{f}"))
        return specs
    for damped in (True, False):
        tag = "damped" if damped else "undamped"
        b = BASE.replace(damped=damped, spring_model="vrd-eq27")
        specs.append(RowSpec(f"vrd-eq27-{tag}", "vrd-eq27", "VRD, Eq 27 (ref.)", damped,
                             "vrd-eq27", 1.0, "M_0", "spring_preload_Nm", b,
                             design.eq27_preload_Nm, paper_key=f"vrd-{tag}"))
    for f in (0.5, 0.2, 0.1):
        specs.append(RowSpec(f"vrd-eq27-leg-{f}", f"vrd-eq27 (m_l = {f} m_l,ref)",
                             f"VRD, Eq 27 (m_l = {f} m_l,ref)", True, "vrd-eq27", f, "M_0",
                             "spring_preload_Nm",
                             _leg_mass_base(f).replace(spring_model="vrd-eq27"),
                             design.eq27_preload_Nm, paper_key=f"vrd-leg-{f}"))
    return specs


def _fit(ctx: Context, spec: RowSpec, y_star: float, e_star: float, h0: float) -> dict[str, Any]:
    """Eqs 35-36: lambda_1 and the drop height so that Y_d = Y_d* and E_d = E_d*."""
    nfev = [0]

    def resid(x: np.ndarray) -> np.ndarray:
        nfev[0] += 1
        try:
            p = spec.make(x[0], x[1])
        except ValueError:
            return np.array([1e3, 1e3])
        m = ctx.one(p)
        return np.array([(y_star - m.Y_d) / y_star, (e_star - m.E_d) / e_star])

    x0 = np.array([spec.lambda1_guess, h0])
    best_x, best_err, method = x0, math.inf, ""
    try:
        sol = optimize.root(resid, x0, method="hybr", options={"xtol": 1e-14})
        err = float(np.max(np.abs(resid(sol.x))))
        if err < best_err:
            best_x, best_err, method = sol.x, err, "scipy.optimize.root (hybr)"
    except (ValueError, RuntimeError):
        pass
    if not best_err < 1e-10:
        sol = optimize.least_squares(
            resid, best_x if math.isfinite(best_err) else x0,
            bounds=([1e-9, 1e-4], [np.inf, np.inf]), xtol=1e-15, ftol=1e-15, gtol=1e-15,
            x_scale=np.abs(x0) + 1e-3, max_nfev=400)
        err = float(np.max(np.abs(resid(sol.x))))
        if err < best_err:
            best_x, best_err, method = sol.x, err, "scipy.optimize.least_squares (trf)"
    return {"x": best_x, "fit_error": best_err, "nfev": nfev[0], "method": method}


def _row_result(ctx: Context, spec: RowSpec, p: LanderParams, fit: dict[str, Any]) -> dict[str, Any]:
    m = ctx.one(p, ctx.settings.table_duration_s)
    return {
        "key": spec.key, "config": spec.config, "label": spec.label, "damped": spec.damped,
        "spring_model": spec.spring_model, "leg_mass_kg": p.leg_mass_kg,
        "leg_mass_factor": spec.leg_mass_factor, "lander_mass_kg": p.lander_mass_kg,
        "lambda1_name": spec.lambda1_name, "lambda1": spec.lambda1_reported(p),
        "fit_parameter": {spec.fit_field: float(getattr(p, spec.fit_field)),
                          "drop_height_m": p.drop_height_m} if spec.fitted else {},
        "fitted": spec.fitted, "fit_method": fit.get("method", ""), "fit_nfev": fit.get("nfev", 0),
        "lambda2_name": "D", "lambda2": m.D, "drop_height_m": p.drop_height_m,
        "fit_error": fit["fit_error"], "Y_d": m.Y_d, "E_d": m.E_d,
        "peak_deceleration": m.peak_deceleration_stroke, "peak_deceleration_run": m.peak_deceleration,
        "theoretical_best": m.theoretical_best, "eta_E_eff": m.eta_E_eff,
        "rebound_height": m.rebound_height, "bottomed_out": m.bottomed_out, "crashed": m.crashed,
        "deceleration_time": m.deceleration_time, "params": p, "metrics": m,
    }


def _fit_rows(ctx: Context, specs: list[RowSpec], y_star: float, e_star: float, h0: float,
              description: str) -> list[dict[str, Any]]:
    rows = []
    with ctx.progress.task(description, len(specs)) as adv:
        for spec in specs:
            if spec.fitted:
                fit = _fit(ctx, spec, y_star, e_star, h0)
                p = spec.make(*fit["x"])
            else:
                ref = reference(ctx)
                p = ref["params"]
                fit = {"fit_error": ref["fit_error"], "method": "reference (brentq on H)",
                       "nfev": 0}
            rows.append(_row_result(ctx, spec, p, fit))
            adv()
    return rows


def _add_eps(rows: list[dict[str, Any]], refs: dict[bool, dict[str, Any]]) -> None:
    """Eq 34 as Table 4 prints it (signed): against the VRD row of the same damping, or, for the
    VRD and leg-mass rows (the paper's parentheses), against the row's own theoretical best."""
    paper = {r["key"]: r for r in PV.TABLE4}
    for r in rows:
        vs = paper[r["paper_key"]]["eps_vs"] if r.get("paper_key") in paper else "reference"
        r["eps_vs"] = vs
        if vs == "theoretical":
            r["eps_peak"] = r["peak_deceleration"] / r["theoretical_best"] - 1.0
            r["eps_eta"] = r["eta_E_eff"] - 1.0
        else:
            ref = refs[r["damped"]]
            r["eps_peak"] = r["peak_deceleration"] / ref["peak_deceleration"] - 1.0
            r["eps_eta"] = r["eta_E_eff"] / ref["eta_E_eff"] - 1.0


def table4_rows(ctx: Context) -> dict[str, Any]:
    if "table4" in ctx._cache:
        return ctx._cache["table4"]
    ref = reference(ctx)
    y_star, e_star, h0 = ref["Y_d_star"], ref["E_d_star"], ref["H_star"]
    rows = _fit_rows(ctx, _row_specs(ref, eq27=False), y_star, e_star, h0, "Table 4 fits (Eqs 35-36)")
    for r, spec in zip(rows, _row_specs(ref, eq27=False)):
        r["paper_key"] = spec.paper_key
    by_key = {r["key"]: r for r in rows}
    _add_eps(rows, {True: by_key["vrd-damped"], False: by_key["vrd-undamped"]})
    eq27_specs = _row_specs(ref, eq27=True)
    eq27 = _fit_rows(ctx, eq27_specs, y_star, e_star, h0, "Table 4, Eq 27 VRD fits")
    for r, spec in zip(eq27, eq27_specs):
        r["paper_key"] = spec.paper_key
    e_by = {r["key"]: r for r in eq27}
    _add_eps(eq27, {True: e_by["vrd-eq27-damped"], False: e_by["vrd-eq27-undamped"]})
    out = {"rows": rows, "by_key": by_key, "eq27": eq27, "eq27_by_key": e_by}
    ctx._cache["table4"] = out
    return out


def _sensitivity(ctx: Context) -> list[dict[str, Any]]:
    """The reference with one parameter the paper does not give changed (H refitted to Y_d*)."""
    if "sensitivity" in ctx._cache:
        return ctx._cache["sensitivity"]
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
            h, err = _drop_for_stroke(ctx, b, BASE.stroke_m)
            m = ctx.one(b.replace(drop_height_m=h))
            rows.append({"case": label, "change": change, "drop_height_m": h, "D": m.D,
                         "E_d": m.E_d, "peak_deceleration": m.peak_deceleration_stroke,
                         "eta_E_eff": m.eta_E_eff, "theoretical_best": m.theoretical_best,
                         "fit_error": err})
            adv()
    ctx._cache["sensitivity"] = rows
    return rows


# ============================================================================== Table 2 ==
def section_table2(ctx: Context) -> None:
    ref = reference(ctx)
    d = ref["design"]
    m2 = ref["table2_drop_metrics"]
    mr = ref["metrics"]
    P2 = PV.TABLE2_CHARACTERISTICS
    where = "Table 2"
    # fixed and optimised parameters: the model's defaults against the table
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
        param_rows.append([name, _num(val), _num(defaults[name]), unit,
                           "yes" if math.isclose(val, defaults[name], rel_tol=1e-12, abs_tol=1e-15)
                           else "no"])

    m_total = BASE.total_mass_per_leg_kg
    v0 = BASE.touchdown_speed_m_s
    torque = d.torque_Nm
    mean_torque = float(np.trapezoid(torque, d.phi_grid) / d.stroke_angle_rad)
    # where along the stroke the drum torque F_c s cos(theta) equals the paper's M_0
    theta = BASE.rest_angle_rad + d.phi_grid
    i_match = int(np.argmin(np.abs(torque - P2["M_0"][0])))
    stop_dist = v0**2 / (2.0 * (BASE.design_foot_force_N / m_total - BASE.gravity_m_s2))
    weight_work = m_total * BASE.gravity_m_s2 * BASE.stroke_m
    ke_total = 0.5 * m_total * v0**2
    stroke_energy = d.target_energy_J

    bottom_text = ("bottoms out" if m2.bottomed_out
                   else f"does not bottom out (Y_d = {_num(m2.Y_d)} m)")
    out_rows = []

    def add(q: str, model: float, unit: str, what: str, cat: str = "", reason: str = "") -> None:
        c = ctx.compare(where, q, P2[q][0], model, unit, cat, reason, what)
        out_rows.append(c)

    add("E_d", d.target_energy_J, "J", "design energy F_c Y_d = (m/3) g H of the synthesis")
    add("M_0", d.preload_torque_Nm, "N m",
        "drum torque at touchdown (the preload torque the leg feels)", REASON_PAPER,
        f"The paper does not say how M_0 follows from the drum. The synthesis makes the drum "
        f"torque exactly F_c s cos(theta) (Eqs 7, 10): {_num(d.preload_torque_Nm)} N m at "
        f"touchdown, {_num(float(torque[-1]))} N m at full stroke, {_num(mean_torque)} N m on "
        f"average, {_num(d.eq27_preload_Nm)} N m as the least-squares M_0 of Eq 27. The printed "
        f"{_num(P2['M_0'][0])} N m is the drum torque only at theta = "
        f"{_num(math.degrees(theta[i_match]), 3)} deg, {_num(math.degrees(d.phi_grid[i_match]), 3)}"
        f" deg into the stroke, and Table 4 gives {_num(PV.TABLE4[3]['lambda1'])} N m for the "
        f"same design.")
    add("F_y", BASE.design_foot_force_N, "N", "design foot force F_c = E_d / Y_d")
    add("eta_E", d.eta_E, "-", "Eq 4 for the spring (synthesis)")
    add("eta_E_eff", d.eta_E_eff_quasi_static, "-",
        "mean / max of the quasi-static foot force of the synthesised drum")
    add("D", m2.D, "m", "simulated, Table 2 drop H = 0.5 m", f"{REASON_MODEL}; {REASON_PAPER}",
        f"At H = 0.5 m the model's leg {bottom_text}: the "
        f"drum stores F_c Y_d = {_num(stroke_energy)} J, the touchdown kinetic energy of the "
        f"chassis alone, while the ground has to stop the chassis and the leg "
        f"({_num(ke_total)} J) and take the weight's work over the stroke ({_num(weight_work)} J). "
        f"The printed D = {_num(P2['D'][0])} m would mean a deceleration space of "
        f"{_num(P2['D'][0] - 0.5)} m, {_pct((P2['D'][0] - 0.5) / BASE.stroke_m, 0, False)} of "
        f"the design stroke, although a constant foot force F_y on m/3 + m_l needs "
        f"{_num(stop_dist)} m to stop the lander from {_num(v0)} m/s; Table 4 prints "
        f"D = {_num(PV.TABLE4[3]['lambda2'])} m for the same design.")
    add("peak_deceleration", m2.peak_deceleration_stroke, "m/s^2",
        "simulated, Table 2 drop H = 0.5 m", f"{REASON_MODEL}; {REASON_PAPER}",
        f"The model bottoms out at H = 0.5 m (see D), and at the reference drop H* = "
        f"{_num(ref['H_star'])} m, where it uses exactly Y_d = {_num(BASE.stroke_m)} m, its peak "
        f"is {_num(mr.peak_deceleration_stroke)} m/s^2 (the leg strikes the ground, see "
        f"Table 4). Table 4 prints {_num(PV.TABLE4[3]['peak_deceleration'])} m/s^2 for the same "
        f"design.")

    ctx.save_csv("table2.csv", [c.row() for c in out_rows])
    ctx.data["table2"] = {
        "rows": [c.row() for c in out_rows],
        "reference_drop": {"H_star": ref["H_star"], "D": mr.D, "E_d": mr.E_d,
                           "peak_deceleration": mr.peak_deceleration_stroke,
                           "eta_E_eff": mr.eta_E_eff},
        "parameters_match_table2": all(r[4] == "yes" for r in param_rows),
    }
    lines = [
        "## Table 2: the reference design",
        "",
        "The model's defaults against Table 2's parameters:",
        "",
        _md_table(["parameter", "Table 2", "model default", "unit as printed", "equal"],
                  param_rows),
        "",
        "Characteristics (the model computes each; deviation = (model - paper) / |paper|):",
        "",
        _md_table(["quantity", "paper", "model", "unit", "deviation", "within 2 %", "model value is"],
                  [[c.quantity, _num(c.paper, 6), _num(c.model, 6), c.unit, _pct(c.deviation),
                    "yes" if c.reproduced else "**no**", c.note] for c in out_rows]),
        "",
        f"The same design simulated at the reference drop H* = {_num(ref['H_star'], 6)} m "
        f"(Y_d = Y_d* = {_num(BASE.stroke_m)} m): D = {_num(mr.D, 5)} m, E_d = "
        f"{_num(mr.E_d, 5)} J, peak deceleration {_num(mr.peak_deceleration_stroke)} m/s^2, "
        f"dynamic eta_E,eff = {_pct(mr.eta_E_eff, 2, False)}. At Table 2's H = 0.5 m: "
        f"Y_d = {_num(m2.Y_d, 5)} m, E_d = {_num(m2.E_d, 5)} J, bottomed out: "
        f"{_num(m2.bottomed_out)}, peak {_num(m2.peak_deceleration_stroke)} m/s^2.",
        "",
    ]
    for c in out_rows:
        if not c.reproduced:
            lines += [f"- **{c.quantity}** ({c.reason_category}): {c.reason}"]
    ctx.report["table2"] = "\n".join(lines) + "\n"


# ============================================================================== Table 4 ==
def _paper_row(key: str | None) -> dict[str, Any]:
    for r in PV.TABLE4:
        if r["key"] == key:
            return r
    return {}


def _table4_json_row(r: dict[str, Any]) -> dict[str, Any]:
    pr = _paper_row(r.get("paper_key"))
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


def _theoretical_row(ref: dict[str, Any]) -> dict[str, Any]:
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


def _paper_self_checks() -> list[dict[str, Any]]:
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


def section_table4(ctx: Context) -> None:
    ref = reference(ctx)
    t4 = table4_rows(ctx)
    rows, eq27 = t4["rows"], t4["eq27"]
    sens = _sensitivity(ctx)
    m_ref = ref["metrics"]
    mt = BASE.total_mass_per_leg_kg
    g = BASE.gravity_m_s2
    e2 = PV.TABLE2_CHARACTERISTICS["E_d"][0]
    checks = _paper_self_checks()
    where = "Table 4"

    lam_reason = (
        f"lambda_1 is whatever makes this model's Y_d and E_d equal the reference's. It carries "
        f"the reference's E_d* = {_num(ref['E_d_star'])} J (the simulated Eq 28 of the "
        f"synthesised drum at Y_d* = {_num(ref['Y_d_star'])} m) and the energy the leg, the "
        f"hinge and the ground take, which depend on the leg's mass position and inertia and the "
        f"preload sharpness f, none of them given by the paper.")
    d_reason = (
        f"D = H + Y_d, and in this model E_d is close to (m/3 + m_l) g D "
        f"({_num(mt * g * m_ref.D)} J against E_d* = {_num(ref['E_d_star'])} J for the reference): the fitted D "
        f"is set by E_d*. The paper's D values correspond to E_d = {_num(mt * g * PV.TABLE4[3]['lambda2'])}"
        f" J, close to Table 2's design energy {_num(e2)} J (which a drop that uses Y_d = "
        f"{_num(BASE.stroke_m)} m exceeds by the weight's work over the stroke and the damping), "
        f"and are below Table 2's own D = {_num(PV.TABLE2_CHARACTERISTICS['D'][0])} m for the "
        f"same design.")
    peak_reason_base = (
        "The peak comes from the first milliseconds after touchdown, when the light leg strikes "
        "the ground and rings (see Figure 9); its height depends on where the leg's mass sits, "
        "its inertia and the preload sharpness f, which the paper does not give (the sensitivity "
        f"table below spans {_num(min(s['peak_deceleration'] for s in sens))} to "
        f"{_num(max(s['peak_deceleration'] for s in sens))} m/s^2 for the reference).")
    eta_reason = (
        "eta_E,eff is read here as theoretical best / peak (Eq 4 applied to the deceleration "
        "history); the paper's printed values do not follow from its own peaks this way (e.g. "
        f"{_num(PV.TABLE4_THEORETICAL_BEST['peak_deceleration'])} / "
        f"{_num(PV.TABLE4[3]['peak_deceleration'])} = "
        f"{_pct(checks[3]['best_over_peak'], 2, False)} against the printed "
        f"{_pct(PV.TABLE4[3]['eta_E_eff'], 2, False)}), and the peak itself differs.")

    def compare_rows(rs: list[dict[str, Any]], label_prefix: str) -> None:
        for r in rs:
            pr = _paper_row(r["paper_key"])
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
                        peak_reason_base + f" This row's peak: {_num(r['peak_deceleration'])} m/s^2.")
            ctx.compare(w, "eta_E,eff", pr["eta_E_eff"], r["eta_E_eff"], "-",
                        f"{REASON_PAPER}; {REASON_UNSTATED}", eta_reason)

    compare_rows(rows, "")
    tb = PV.TABLE4_THEORETICAL_BEST
    ctx.compare(f"{where}, Theoretical best", "peak deceleration", tb["peak_deceleration"],
                m_ref.theoretical_best, "m/s^2", f"{REASON_PAPER}; {REASON_MODEL}",
                f"v^2 / (2 Y_d*) at the reference drop H* = {_num(ref['H_star'])} m; the paper's "
                f"Discussion prints {_num(PV.TEXT_CLAIMS['theoretical_best_discussion']['value'])}"
                " m/s^2 for the same quantity.")
    compare_rows(eq27, " (Eq 27 variant)")

    json_rows = [_table4_json_row(r) for r in rows] + [_theoretical_row(ref)]
    eq27_json = [_table4_json_row(r) for r in eq27]
    ctx.data["table4"] = json_rows
    ctx.data["table4_eq27"] = eq27_json
    ctx.data["reference"] = {
        "H_star": ref["H_star"], "Y_d_star": ref["Y_d_star"], "E_d_star": ref["E_d_star"],
        "D": m_ref.D, "theoretical_best": m_ref.theoretical_best, "fit_error": ref["fit_error"],
    }
    ctx.data["table4_sensitivity"] = sens
    ctx.data["table4_paper_self_checks"] = checks

    def flat(j: dict[str, Any]) -> dict[str, Any]:
        out = {k: v for k, v in j.items() if k not in ("paper", "fit_parameter")}
        for k, v in (j.get("fit_parameter") or {}).items():
            out[f"fit_{k}"] = v
        for k, v in j["paper"].items():
            out[f"paper_{k}"] = v
        return out

    ctx.save_csv("table4.csv", [flat(j) for j in json_rows])
    ctx.save_csv("table4_eq27.csv", [flat(j) for j in eq27_json])
    ctx.save_csv("table4_sensitivity.csv",
                 [{k: (json.dumps(v) if isinstance(v, dict) else v) for k, v in s.items()}
                  for s in sens])

    def table(rs: list[dict[str, Any]], with_best: bool) -> str:
        body = []
        for r in rs:
            pr = _paper_row(r["paper_key"])
            body.append([
                r["label"], "yes" if r["damped"] else "no",
                f"{r['lambda1_name']} = {_num(r['lambda1'])}",
                f"{pr['lambda1_name']} = {_num(pr['lambda1'])}",
                _num(r["lambda2"], 4), _num(pr["lambda2"], 4),
                f"{r['fit_error']:.1e}",
                _num(r["peak_deceleration"]), _num(pr["peak_deceleration"]),
                _pct(r["eps_peak"]) if r["eps_vs"] == "reference" else f"({_pct(r['eps_peak'])})",
                _pct(pr["eps_peak"]) if pr["eps_vs"] == "reference" else f"({_pct(pr['eps_peak'])})",
                _pct(r["eta_E_eff"], 2, False), _pct(pr["eta_E_eff"], 2, False),
                _pct(r["eps_eta"]) if r["eps_vs"] == "reference" else f"({_pct(r['eps_eta'])})",
                _pct(pr["eps_eta"]) if pr["eps_vs"] == "reference" else f"({_pct(pr['eps_eta'])})",
                _num(r["rebound_height"]), _num(r["bottomed_out"]),
            ])
        if with_best:
            body.append(["Theoretical best", "—", "—", "—", "—", "—", "—",
                         _num(m_ref.theoretical_best), _num(tb["peak_deceleration"]), "—", "—",
                         "100.00 %", "100.00 %", "—", "—", "—", "—"])
        return _md_table(
            ["spring design", "damped", "λ₁ model", "λ₁ paper", "λ₂ = D model [m]",
             "D paper [m]", "fit error (Eq 35)", "ÿ_G,max model [m/s²]", "paper",
             "ε_ÿ model", "ε_ÿ paper", "η_E,eff model", "paper", "ε_η model", "ε_η paper",
             "rebound [m]", "bottomed out"], body)

    # deviation table of the main numbers
    dev_rows = []
    for r in rows:
        pr = _paper_row(r["paper_key"])
        dev_rows.append([r["label"], "yes" if r["damped"] else "no",
                         _pct(_dev(r["lambda1"], pr["lambda1"])), _pct(_dev(r["lambda2"], pr["lambda2"])),
                         _pct(_dev(r["peak_deceleration"], pr["peak_deceleration"])),
                         _pct(_dev(r["eta_E_eff"], pr["eta_E_eff"]))])
    dev_rows.append(["Theoretical best", "—", "—", "—",
                     _pct(_dev(m_ref.theoretical_best, tb["peak_deceleration"])), "—"])
    damped_rows = [r for r in rows if r["damped"] and r["leg_mass_factor"] == 1.0]
    best_damped = min(damped_rows, key=lambda r: r["peak_deceleration"])
    leg_series = [t4["by_key"]["vrd-damped"]] + [t4["by_key"][f"vrd-leg-{f}"] for f in (0.5, 0.2, 0.1)]
    sens_rows = [[s["case"], _num(s["drop_height_m"]), _num(s["D"]), _num(s["E_d"]),
                  _num(s["peak_deceleration"]), _pct(s["eta_E_eff"], 2, False)] for s in sens]
    check_rows = [[c["label"], "yes" if c["damped"] else "no", _pct(c["eps_peak_printed"]),
                   _pct(c["eps_peak_recomputed"]), _pct(c["eps_eta_printed"]),
                   _pct(c["eps_eta_recomputed"]), "yes" if c["consistent"] else "**no**"]
                  for c in checks]
    lines = [
        "## Table 4: the iso-energetic comparison",
        "",
        f"Reference (E_d*, Y_d*): the synthesised Table 2 drum, damped, at H* = "
        f"{_num(ref['H_star'], 7)} m, where its chassis travel from touchdown to the inversion "
        f"point equals the design stroke Y_d* = {_num(ref['Y_d_star'])} m (|error| "
        f"{ref['fit_error']:.1e}); its Eq 28 gives E_d* = {_num(ref['E_d_star'], 7)} J. Every "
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
        _md_table(["spring design", "damped", "λ₁", "λ₂ = D", "ÿ_G,max", "η_E,eff"], dev_rows),
        "",
        f"In this model the lowest damped peak is that of **{best_damped['label']}** "
        f"({_num(best_damped['peak_deceleration'])} m/s^2; the synthesised VRD: "
        f"{_num(t4['by_key']['vrd-damped']['peak_deceleration'])} m/s^2). Lighter legs bring "
        "the VRD peak down: " + ", ".join(
            f"m_l = {_num(r['leg_mass_kg'], 3)} kg: {_num(r['peak_deceleration'])} m/s^2"
            for r in leg_series) + f" (theoretical best {_num(m_ref.theoretical_best)} m/s^2).",
        "",
        "### The VRD rows with the Eq 27 approximation (λ₁ = M_0 fitted, k of Eq 27 from its "
        "least-squares fit to the drum)",
        "",
        "The paper's VRD rows print a fitted λ₁ = M_0, so the paper's simulator ran Eq 27 for "
        "them. The same rows with Eq 27 (k = "
        f"{_num(ref['design'].eq27_rate_Nm_per_rad)} N m/rad), fitted to the same E_d*, Y_d*:",
        "",
        table(eq27, False),
        "",
        "### Sensitivity of the reference to values the paper does not give",
        "",
        "The reference with one value changed, H refitted so that Y_d = Y_d*:",
        "",
        _md_table(["case", "H [m]", "D [m]", "E_d [J]", "ÿ_G,max [m/s²]", "η_E,eff"], sens_rows),
        "",
        "### The paper's percentages recomputed from its own printed values",
        "",
        _md_table(["row", "damped", "ε_ÿ printed", "ε_ÿ recomputed", "ε_η printed",
                   "ε_η recomputed", "consistent"], check_rows),
        "",
        f"Theoretical best: Table 4 prints {_num(tb['peak_deceleration'])} m/s^2, the Discussion "
        f"{_num(PV.TEXT_CLAIMS['theoretical_best_discussion']['value'])} m/s^2.",
        "",
        "Reasons for the numbers of this table that do not reproduce (see also the closing list):",
        "",
        f"- **λ₁** ({REASON_MODEL}): {lam_reason}",
        f"- **λ₂ = D** ({REASON_PAPER}; {REASON_MODEL}): {d_reason}",
        f"- **ÿ_G,max and ε_ÿ** ({REASON_UNSTATED}): {peak_reason_base}",
        f"- **η_E,eff and ε_η** ({REASON_PAPER}; {REASON_UNSTATED}): {eta_reason}",
        "",
    ]
    ctx.report["table4"] = "\n".join(lines)


# ============================================================================= Figure 6 ==
def section_fig6(ctx: Context) -> None:
    plt = _plt()
    d = synthesize(BASE)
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
    name = ctx.save_fig(fig, "fig6_vrd_profile.png")
    radius = np.hypot(d.profile[:, 0], d.profile[:, 1])
    rows = [{"alpha_rad": a, "beta_rad": b, "x_m": x, "y_m": y}
            for a, b, (x, y) in zip(d.alpha, d.beta, d.profile)]
    ctx.save_csv("fig6_vrd_profile.csv", rows)
    ctx.data["fig6"] = {"file": name, "delta_alpha_rad": d.delta_alpha_rad,
                        "delta_beta_rad": d.stroke_angle_rad, "profile_points": len(rows),
                        "radius_min_m": float(radius.min()), "radius_max_m": float(radius.max()),
                        "feasible": d.feasible}
    ctx.report["fig6"] = "\n".join([
        "## Figure 6: the synthesised VRD",
        "",
        f"![Figure 6]({name})",
        "",
        f"Eq 11 integrated with Dormand-Prince from α = β = 0 at the end of the stroke; Δβ = "
        f"{_num(math.degrees(d.stroke_angle_rad))}° (Eq 5), Δα = "
        f"{_num(math.degrees(d.delta_alpha_rad))}° (Eq 14), {len(rows)} profile points at δα = "
        f"{PV.TEXT_CLAIMS['synthesis_step']['value']} rad, profile radius "
        f"{_num(radius.min() * 1e3)}-{_num(radius.max() * 1e3)} mm, spring preload F_1,p = "
        f"{_num(d.preload_force_N)} N (Eq 9), feasible: {_num(d.feasible)} (margin C_d - "
        f"max|dg/dα| = {_num(d.min_centre_distance_margin_m * 1e3)} mm). The idler pulley and "
        "the cables of the paper's figure are not drawn: the paper does not place them.",
        "",
    ])


# ============================================================================= Figure 8 ==
def _torque_curve(p: LanderParams, phi: np.ndarray) -> np.ndarray:
    """The moment M_k(phi) exactly as the simulator evaluates it."""
    tables = TableSet()
    row = pack(p, tables)
    out = np.empty_like(phi)
    for i, x in enumerate(phi):
        v = K.spring_torque(float(x), row, tables.array)
        out[i] = v[0] if isinstance(v, tuple) else v
    return out


def section_fig8(ctx: Context) -> None:
    plt = _plt()
    t4 = table4_rows(ctx)
    by, eq = t4["by_key"], t4["eq27_by_key"]
    dbeta = BASE.stroke_angle_rad
    phi = np.linspace(-0.08, dbeta * 1.04, 600)
    deg = np.degrees(phi)
    fig, (a, b) = plt.subplots(1, 2, figsize=(9.0, 3.6))
    curves = [
        ("linear-damped", "k", "-", "(A) linear"),
        ("zero-stiffness-damped", "tab:green", ":", "(C) preloaded, k_p = 0"),
        ("preloaded-damped", "tab:blue", "--", "(B) preloaded, M_0 = 1 N m"),
        ("vrd-damped", "tab:red", "-.", "(D) synthesised VRD"),
    ]
    data = {"phi_rad": phi}
    for key, color, ls, label in curves:
        r = by[key]
        tq = _torque_curve(r["params"], phi)
        data[key] = tq
        lam = f"{r['lambda1_name']} = {_num(r['lambda1'], 3)}"
        a.plot(deg, tq, color=color, ls=ls, lw=1.5, label=f"{label} ({lam})")
    for ax in (a, b):
        ax.axvline(math.degrees(dbeta), color="grey", lw=0.8, ls=":")
        ax.set_xlabel("leg deflection φ from touchdown [deg]")
        ax.set_ylabel("moment ‖M_k‖ [N m]")
    a.set_title("(a) moment of every spring (damped fits)")
    a.legend(loc="upper left")
    vrd = _torque_curve(by["vrd-damped"]["params"], phi)
    b.plot(deg, vrd, color="tab:red", lw=1.8, label="synthesised VRD (drum)")
    for key, ls, label in (("vrd-eq27-damped", "--", "Eq 27, damped fit"),
                           ("vrd-eq27-undamped", ":", "Eq 27, undamped fit")):
        r = eq[key]
        tq = _torque_curve(r["params"], phi)
        data[key] = tq
        b.plot(deg, tq, ls=ls, lw=1.5, label=f"{label} (M_0 = {_num(r['lambda1'], 3)} N m)")
    d = synthesize(BASE)
    lsq = _torque_curve(BASE.replace(spring_model="vrd-eq27"), phi)
    data["vrd-eq27-least-squares"] = lsq
    b.plot(deg, lsq, color="grey", lw=1.0,
           label=f"Eq 27, least squares (M_0 = {_num(d.eq27_preload_Nm, 3)}, "
                 f"k = {_num(d.eq27_rate_Nm_per_rad, 3)})")
    b.set_title("(b) synthesised VRD against its Eq 27 approximation")
    b.legend(loc="upper left")
    fig.suptitle("Figure 8: moment against leg angle (dotted line: full stroke Δβ)", y=1.02)
    name = ctx.save_fig(fig, "fig8_spring_moments.png")
    ctx.save_csv("fig8_spring_moments.csv",
                 [{k: float(v[i]) for k, v in data.items()} for i in range(len(phi))])
    inside = (phi >= 0) & (phi <= dbeta)
    rms = {k: float(np.sqrt(np.mean((data[k][inside] - vrd[inside]) ** 2)))
           for k in ("vrd-eq27-damped", "vrd-eq27-undamped", "vrd-eq27-least-squares")}
    ctx.data["fig8"] = {"file": name, "rms_vs_drum_Nm": rms}
    ctx.report["fig8"] = "\n".join([
        "## Figure 8: moment against leg angle",
        "",
        f"![Figure 8]({name})",
        "",
        "Every curve is the simulator's own torque function evaluated at the fitted parameters. "
        f"The drum torque rises from {_num(float(d.torque_Nm[0]))} N m at touchdown to "
        f"{_num(float(d.torque_Nm[-1]))} N m at full stroke (the upward curvature the paper "
        "describes); in the simulator the preload engages through the arctan of Eq 26 over the "
        "first degree. RMS difference of the Eq 27 curves from the drum over the stroke: " +
        ", ".join(f"{k}: {_num(v)} N m" for k, v in rms.items()) + ". The sharpness f of Eqs "
        f"26-27 is not given by the paper; the model uses f = {_num(BASE.preload_sharpness_per_rad)}"
        " /rad.",
        "",
    ])


# ====================================================================== Figures 9, 10 ==
def _history(ctx: Context, p: LanderParams, duration: float) -> dict[str, np.ndarray]:
    key = ("history", p, duration)
    if key in ctx._cache:
        return ctx._cache[key]
    r = simulate_drop(p, sim_dt=ctx.settings.sim_dt, duration_s=duration, record_every=1)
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
    ctx._cache[key] = h
    return h


_FIG9_ROWS = (
    ("vrd-damped", "(a) VRD"),
    ("linear-damped", "(b) linear, no preload"),
    ("zero-stiffness-damped", "(c) preloaded, k_p = 0"),
    ("preloaded-damped", "(d) preloaded, k_p > 0"),
)


def _histories_fig9(ctx: Context) -> dict[str, dict[str, np.ndarray]]:
    if "fig9_histories" in ctx._cache:
        return ctx._cache["fig9_histories"]
    t4 = table4_rows(ctx)
    with ctx.progress.task("time histories, Figures 9-10", len(_FIG9_ROWS)) as adv:
        out = {}
        for key, _ in _FIG9_ROWS:
            out[key] = _history(ctx, t4["by_key"][key]["params"], ctx.settings.history_duration_s)
            adv()
    ctx._cache["fig9_histories"] = out
    return out


def section_fig9(ctx: Context) -> None:
    plt = _plt()
    hs = _histories_fig9(ctx)
    fig, axes = plt.subplots(2, 4, figsize=(11, 4.8), sharex=True, sharey="row")
    rows = []
    for j, (key, title) in enumerate(_FIG9_ROWS):
        h = hs[key]
        top, bot = axes[0, j], axes[1, j]
        top.plot(h["t"], h["y"] * 1e3, color="tab:blue", lw=1.2, label="y_G")
        bot.plot(h["t"], h["acc"], color="tab:blue", lw=0.9, label="ÿ_G")
        for ax in (top, bot):
            ax.axvline(h["t_inv"], color="red", lw=1.2, label="inversion point")
        top.set_title(title)
        bot.set_xlabel("time since touchdown [s]")
        m = h["metrics"]
        rows.append({"config": key, "inversion_time_s": m.deceleration_time,
                     "peak_deceleration": m.peak_deceleration_stroke, "Y_d": m.Y_d})
    axes[0, 0].set_ylabel("chassis height y_G [mm]")
    axes[1, 0].set_ylabel("deceleration ÿ_G [m/s²]")
    axes[0, 0].legend(loc="upper right")
    axes[1, 0].legend(loc="upper right")
    fig.suptitle("Figure 9: damped configurations (Table 4 fits): y_G and ÿ_G against time",
                 y=1.01)
    name = ctx.save_fig(fig, "fig9_damped_time_histories.png")
    ctx.data["fig9"] = {"file": name, "rows": rows}
    ctx.report["fig9"] = "\n".join([
        "## Figure 9: y_G and ÿ_G of the damped configurations",
        "",
        f"![Figure 9]({name})",
        "",
        "Deceleration positive when the chassis is slowed (kinematic ÿ_G of the chassis); red "
        "line: the inversion point. " + "; ".join(
            f"{dict(_FIG9_ROWS)[r['config']]}: inversion {_num(r['inversion_time_s'] * 1e3)} ms "
            f"after touchdown, peak {_num(r['peak_deceleration'])} m/s^2" for r in rows) + ".",
        "",
    ])


def section_fig10(ctx: Context) -> None:
    plt = _plt()
    hs = _histories_fig9(ctx)
    fig, axes = plt.subplots(2, 4, figsize=(11, 4.8), sharex=True, sharey="row")
    rows = []
    for j, (key, title) in enumerate(_FIG9_ROWS):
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
        i_inv = int(np.searchsorted(h["t"], h["t_inv"]))
        rows.append({"config": key, "E_d_at_inversion": float(h["E_d"][min(i_inv, len(h["t"]) - 1)]),
                     "E_d_th_final": float(h["E_th"][-1]), "E_d_metric": h["metrics"].E_d})
    axes[0, 0].set_ylabel("deceleration ÿ_G [m/s²]")
    axes[1, 0].set_ylabel("deceleration energy E_d [J]")
    axes[0, 0].legend(loc="upper right")
    axes[1, 0].legend(loc="lower right")
    fig.suptitle("Figure 10: ÿ_G and E_d against the theoretical best (damped configurations)",
                 y=1.01)
    name = ctx.save_fig(fig, "fig10_energy_time_histories.png")
    ctx.data["fig10"] = {"file": name, "rows": rows}
    ctx.report["fig10"] = "\n".join([
        "## Figure 10: deceleration and deceleration energy against the theoretical best",
        "",
        f"![Figure 10]({name})",
        "",
        "The theoretical best is the constant deceleration v²/(2Y_d) from touchdown to standstill "
        "in the row's own Y_d; E_d,th is its Eq 28, (m/3 + m_l)(g + ÿ_G,th) times the chassis "
        "travel. E_d at the inversion point against the theoretical total: " + "; ".join(
            f"{dict(_FIG9_ROWS)[r['config']]}: {_num(r['E_d_metric'])} J against "
            f"{_num(r['E_d_th_final'])} J" for r in rows) + ".",
        "",
    ])


# ============================================================================ Figure 12 ==
def section_fig12(ctx: Context) -> None:
    plt = _plt()
    t4 = table4_rows(ctx)
    keys = [("vrd-damped", "(a) m_l = m_l,ref")] + [
        (f"vrd-leg-{f}", f"({c}) m_l = {f} m_l,ref") for f, c in ((0.5, "b"), (0.2, "c"), (0.1, "d"))]
    fig, axes = plt.subplots(1, 4, figsize=(11, 2.9), sharey=True)
    rows = []
    with ctx.progress.task("time histories, Figure 12", len(keys)) as adv:
        for ax, (key, title) in zip(axes, keys):
            r = t4["by_key"][key]
            h = _history(ctx, r["params"], ctx.settings.history_duration_s)
            ax.plot(h["t"], h["acc"], color="tab:blue", lw=0.9, label="ÿ_G")
            ax.plot(h["t"], h["a_th"], color="red", lw=1.3, label="theoretical best")
            ax.axvline(h["t_inv"], color="k", lw=1.0, ls="-.", label="inversion point")
            ax.set_title(f"{title} ({_num(r['leg_mass_kg'] * 1e3, 3)} g)")
            ax.set_xlabel("time since touchdown [s]")
            rows.append({"config": key, "leg_mass_kg": r["leg_mass_kg"],
                         "peak_deceleration": r["peak_deceleration"],
                         "theoretical_best": r["theoretical_best"]})
            adv()
    axes[0].set_ylabel("deceleration ÿ_G [m/s²]")
    axes[0].legend(loc="upper right")
    fig.suptitle("Figure 12: leg-mass series (m/3 + m_l held constant, Table 4 fits)", y=1.03)
    name = ctx.save_fig(fig, "fig12_leg_mass_series.png")
    ctx.data["fig12"] = {"file": name, "rows": rows}
    ctx.report["fig12"] = "\n".join([
        "## Figure 12: the leg-mass series",
        "",
        f"![Figure 12]({name})",
        "",
        "The chassis share m/3 grows by what the leg loses (m/3 + m_l = "
        f"{_num(BASE.total_mass_per_leg_kg)} kg); each row is refitted to E_d*, Y_d*. Peak "
        "against theoretical best: " + "; ".join(
            f"m_l = {_num(r['leg_mass_kg'], 3)} kg: {_num(r['peak_deceleration'])} against "
            f"{_num(r['theoretical_best'])} m/s^2" for r in rows) + ".",
        "",
    ])


# ============================================================================ Figure 11 ==
def _grid(name: str, n: int) -> np.ndarray:
    lo, hi, _ = PV.TABLE5[name]
    return np.linspace(lo, hi, n)


def _map(ctx: Context, base: LanderParams, xname: str, yname: str, shape: tuple[int, int],
         description: str) -> dict[str, np.ndarray]:
    xs, ys = _grid(xname, shape[0]), _grid(yname, shape[1])
    params = [base.replace(**{xname: float(x), yname: float(y)}) for y in ys for x in xs]
    with ctx.progress.task(description, len(params)) as adv:
        ms = ctx.metrics(params, ctx.settings.map_duration_s, adv)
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


def section_fig11(ctx: Context) -> None:
    plt = _plt()
    import matplotlib as mpl
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    ref = reference(ctx)
    base = ref["params"]
    s = ctx.settings
    mg = _map(ctx, base, "lander_mass_kg", "gravity_m_s2", s.mass_gravity_shape,
              "Figure 11a: mass x gravity")
    gr = _map(ctx, base, "ground_stiffness_N_per_m", "ground_friction", s.ground_shape,
              "Figure 11b: stiffness x friction")
    for d in (mg, gr):
        d["infeasible"] = d["crashed"] | d["bottomed"]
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
                 f"over Table 5, reference drop H* = {_num(base.drop_height_m)} m)", y=1.02)
    name = ctx.save_fig(fig, "fig11_max_deceleration_maps.png")

    def long(d: dict[str, np.ndarray], xn: str, yn: str) -> list[dict[str, Any]]:
        return [{xn: float(x), yn: float(y), "peak_deceleration": float(d["peak"][j, i]),
                 "peak_deceleration_as_plotted": 0.0 if d["infeasible"][j, i]
                 else float(d["peak"][j, i]),
                 "infeasible": bool(d["infeasible"][j, i]), "crashed": bool(d["crashed"][j, i]),
                 "bottomed_out": bool(d["bottomed"][j, i]), "Y_d": float(d["Y_d"][j, i])}
                for j, y in enumerate(d["y"]) for i, x in enumerate(d["x"])]

    ctx.save_csv("fig11_mass_gravity.csv", long(mg, "lander_mass_kg", "gravity_m_s2"))
    ctx.save_csv("fig11_stiffness_friction.csv",
                 long(gr, "ground_stiffness_N_per_m", "ground_friction"))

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
    lines_desc = {
        "mass_effect": f"along g = {_num(mg['y'][jg])} m/s^2 (the highest gravity at which every "
                       "mass is feasible), lightest to heaviest mass",
        "gravity_effect": f"along m = {_num(mg['x'][im_])} kg, lowest to highest feasible gravity",
        "friction_effect": f"along k_gd = {_num(gr['x'][jk])} N/m, μ from 0 to the highest "
                           "feasible value",
        "stiffness_effect": f"along μ = {_num(gr['y'][0])}, k_gd from 2000 to 8000 N/m",
    }
    mu_lock = _friction_lock(base)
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
                            f"{_num(mu_lock)} (θ₀ = {_num(math.degrees(base.rest_angle_rad))}°): "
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
        eff_rows.append([k.replace("_", " "), lines_desc[k], _pct(c.paper), _pct(c.model),
                         f"{_num(e.get('peak_from'))} → {_num(e.get('peak_to'))}",
                         "yes" if c.reproduced else "**no**", str(claim["text"])])
    counts = {
        name_: {"points": int(d["peak"].size), "infeasible": int(d["infeasible"].sum()),
                "crashed": int(d["crashed"].sum()), "bottomed_out": int(d["bottomed"].sum())}
        for name_, d in (("mass_gravity", mg), ("stiffness_friction", gr))
    }
    ctx.data["fig11"] = {"file": name, "counts": counts, "effects": eff,
                         "grid_shapes": {"mass_gravity": list(mg["peak"].shape[::-1]),
                                         "stiffness_friction": list(gr["peak"].shape[::-1])},
                         "drop_height_m": base.drop_height_m, "friction_lock_mu": mu_lock,
                         "infeasible_means": "bottomed_out or crashed"}
    cm, cg = counts["mass_gravity"], counts["stiffness_friction"]
    ctx.report["fig11"] = "\n".join([
        "## Figure 11: maximum deceleration maps",
        "",
        f"![Figure 11]({name})",
        "",
        f"Batched simulations over Table 5's domains ({cm['points']} drops for mass × gravity, "
        f"{cg['points']} for stiffness × friction; "
        f"{'coarse grids of --quick' if s.quick else 'Table 5 resolution'}), the reference drum "
        f"at the reference drop H* = {_num(base.drop_height_m)} m, everything else as Table 2 "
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
        _md_table(["effect", "measured", "paper", "model", "ÿ_G,max [m/s²]", "within 2 %",
                   "paper's words"], eff_rows),
        "",
        *[f"- **{k.replace('_', ' ')}** ({reasons[k][0]}): {reasons[k][1]}" for k in eff
          if not eff_cmp[k].reproduced],
        "",
    ])


# ======================================================================= optimisation ==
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
    kw = {OPT_BOUNDS[n][2]: float(v) for n, v in zip(OPT_BOUNDS, x)}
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
    return {"label": label, "x": dict(zip(OPT_BOUNDS, map(float, res.x))),
            "eta_E": d.eta_E, "objective": float(res.fun), "nfev": int(res.nfev),
            "nit": int(res.nit), "feasible": d.feasible, "preload_force_N": d.preload_force_N,
            "M_0": d.preload_torque_Nm, "F_y": p.design_foot_force_N,
            "E_d": d.target_energy_J, "history": history, "wall_s": wall,
            "bounds": {n: b for n, b in zip(OPT_BOUNDS, bounds)}, "message": str(res.message)}


def section_optimisation(ctx: Context) -> None:
    plt = _plt()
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
    ctx.save_csv("optimisation.csv", [c.row() for c in opt_cmp])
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
    name = ctx.save_fig(fig, "optimisation_convergence.png")
    ctx.data["optimisation"] = {
        "file": name, "runs": [{k: v for k, v in r.items()} for r in (run1, run2)],
        "eta_E_table2": eta_t2, "eta_E_table2_with_run1_mass": eta_t2_m1,
        "mass_at_zero_preload_kg": m_limit, "seed": ctx.settings.seed,
    }
    rows = []
    for n, (lo, hi, _) in OPT_BOUNDS.items():
        rows.append([n, PV.TABLE2_OPTIMISED[n][1], _num(PV.TABLE2_OPTIMISED[n][0]),
                     f"[{_num(lo)}, {_num(hi)}]", _num(run1["x"][n]),
                     f"[{_num(capped[list(OPT_BOUNDS).index(n)][0])}, "
                     f"{_num(capped[list(OPT_BOUNDS).index(n)][1])}]", _num(run2["x"][n])])
    rows.append(["η_E", "-", _pct(PV.TABLE2_CHARACTERISTICS["eta_E"][0], 3, False), "",
                 _pct(run1["eta_E"], 3, False), "", _pct(run2["eta_E"], 3, False)])
    rows.append(["M_0 (drum at touchdown)", "N m", _num(PV.TABLE2_CHARACTERISTICS["M_0"][0]), "",
                 _num(run1["M_0"]), "", _num(run2["M_0"])])
    rows.append(["F_y = E_d / Y_d", "N", _num(PV.TABLE2_CHARACTERISTICS["F_y"][0]), "",
                 _num(run1["F_y"]), "", _num(run2["F_y"])])
    rows.append(["spring preload F_1,p", "N", "—", "", _num(run1["preload_force_N"]), "",
                 _num(run2["preload_force_N"])])
    ctx.report["optimisation"] = "\n".join([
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
        _md_table(["parameter", "unit", "Table 2", "bounds (run 1)", "run 1",
                   "bounds (run 2)", "run 2"], rows),
        "",
        f"![optimisation]({name})",
        "",
        f"η_E = E_d k / F_max² = (m/3) g H k / F_max² depends on m alone: at Table 2's design "
        f"η_E = {_pct(eta_t2, 3, False)}; Table 2's r, r₁, w, s, Y_d with run 1's m give "
        f"{_pct(eta_t2_m1, 3, False)} (run 1: {_pct(run1['eta_E'], 3, False)}). The objective "
        f"grows with m until the preload F_1,p vanishes at m = {_num(m_limit, 5)} kg "
        f"(η_E = 1/2), so run 1 ends near that mass ({_num(run1['x']['m'], 5)} kg) and the other "
        "five parameters stop wherever the population was when the drum became buildable; with "
        f"m capped at Table 2's 0.9 kg (run 2) η_E = {_pct(run2['eta_E'], 3, False)}, Table 2's "
        "value, again with arbitrary r, r₁, w, s, Y_d. Table 2's optimised values therefore "
        "cannot be recovered from Eq 32: only its m and η_E are determined (by the bound).",
        "",
    ])


# =========================================================================== rollouts ==
#: The rollouts section's policies when none is given (every shipped agent is added to them).
DEFAULT_ROLLOUT_POLICIES: tuple[str, ...] = (
    "passive-vrd", "passive-linear", "ratchet-at-inversion", "constant-force", "skyhook-ratchet",
)

#: Where the rollouts section looks for shipped agents (the repository's agents/pretrained).
AGENTS_DIR = Path(__file__).resolve().parents[1] / "agents" / "pretrained"

#: Seed of every rollout episode (nothing is drawn in them: the seed only fixes the env's reset).
ROLLOUT_SEED = 0

#: The last-step info entries kept for the rollouts' maps.
_MAP_KEYS = ("peak_over_best", "peak_deceleration", "rebound_height", "bottomed_out", "crashed",
             "settled", "episode_return")


def rollout_policies(spec: str | Sequence[str] | None = None) -> tuple[list[Policy], list[str]]:
    """The rollouts section's policies and notes on what was skipped.

    ``spec`` (names as :func:`vrd_gym.evaluation.resolve_policies` takes them, with the shipped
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


def _one_episode(policy: Policy, env_kwargs: dict[str, Any], record: bool = False):
    """One landing (every rollout is deterministic: nothing drawn, no sensor noise)."""
    return run_episodes(policy, 1, seed=ROLLOUT_SEED, env_kwargs=env_kwargs, record=record)


def _rollout_map(policy: Policy, xname: str, yname: str, xs: np.ndarray, ys: np.ndarray,
                 advance: Callable) -> dict[str, np.ndarray]:
    """One landing per grid point (the domain fixes both parameters); arrays (len(ys), len(xs))."""
    infos = []
    for y in ys:
        for x in xs:
            infos.append(_one_episode(policy, {"domain": {xname: float(x), yname: float(y)}})
                         .infos[0])
            advance(1)
    shp = (len(ys), len(xs))
    return {k: np.array([float(i[k]) for i in infos]).reshape(shp) for k in _MAP_KEYS}


def _safe_description(text: str) -> str:
    return text.replace(str(AGENTS_DIR.parents[1]) + "/", "")


def _time_history_figure(ctx: Context, scen: list[tuple[str, dict[str, Any]]],
                         runs: dict[tuple[str, str], Any], names: list[str]) -> str:
    plt = _plt()
    import matplotlib as mpl

    window = ctx.settings.rollout_history_duration_s
    n = len(scen)
    fig, axes = plt.subplots(4, n, figsize=(3.1 * n, 9.2), sharex=True, sharey="row",
                             squeeze=False, layout="constrained")
    colors = mpl.colormaps["tab10"]
    bests = [runs[(sname, names[0])].infos[0]["best_possible_deceleration"] for sname, _ in scen]
    top_acc = 5.0 * max(bests)  # the axis' top: the first milliseconds' leg strike goes far above
    for j, (sname, _) in enumerate(scen):
        off_scale = []
        for i_pol, pname in enumerate(names):
            b = runs[(sname, pname)]
            h = {k: v[:, 0] for k, v in b.histories.items()}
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


def _map_figure(ctx: Context, gname: str, title: str, xs: np.ndarray, ys: np.ndarray,
                xlabel: str, ylabel: str, res: dict[str, dict[str, np.ndarray]]) -> str:
    plt = _plt()
    import matplotlib as mpl
    from matplotlib.colors import LogNorm, Normalize
    from matplotlib.patches import Rectangle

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
            for j2, i2 in zip(*np.nonzero(res[pname]["bottomed_out"])):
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


def section_rollouts(ctx: Context) -> None:
    ref = reference(ctx)
    s = ctx.settings
    policies = ctx.policies
    names = [p.name for p in policies]
    scen = _rollout_scenarios(ref)
    runs: dict[tuple[str, str], Any] = {}
    with ctx.progress.task("rollouts: time histories", len(scen) * len(policies)) as adv:
        for sname, kwargs in scen:
            for pol in policies:
                runs[(sname, pol.name)] = _one_episode(pol, kwargs, record=True)
                adv()
    f_hist = _time_history_figure(ctx, scen, runs, names)
    summary = []
    for sname, _ in scen:
        for pname in names:
            m = runs[(sname, pname)].infos[0]
            summary.append({"scenario": sname, "policy": pname,
                            **{k: m[k] for k in ("peak_deceleration", "best_possible_deceleration",
                                                 "peak_over_best", "rebound_height",
                                                 "bottomed_out", "crashed", "settled",
                                                 "duration", "episode_return")}})
    ctx.save_csv("rollouts_summary.csv", summary)

    grids = [("mass_gravity", "the Table 5 lander mass × gravity", "lander_mass_kg",
              "gravity_m_s2", s.rollout_mass_gravity_shape, "lander mass m [kg]",
              "gravity g [m/s²]"),
             ("stiffness_friction", "the Table 5 ground stiffness × friction",
              "ground_stiffness_N_per_m", "ground_friction", s.rollout_ground_shape,
              "ground stiffness k_gd [N/m]", "ground friction μ_gd [-]")]
    map_files = []
    map_data: dict[str, Any] = {}
    for gname, title, xn, yn, shape, xl, yl in grids:
        xs, ys = _grid(xn, shape[0]), _grid(yn, shape[1])
        res: dict[str, dict[str, np.ndarray]] = {}
        with ctx.progress.task(f"rollouts: maps over {gname}",
                               len(xs) * len(ys) * len(policies)) as adv:
            for pol in policies:
                res[pol.name] = _rollout_map(pol, xn, yn, xs, ys, adv)
        map_files.append(_map_figure(ctx, gname, title, xs, ys, xl, yl, res))
        rows_csv = []
        for pname, d in res.items():
            for j2, y in enumerate(ys):
                for i2, x in enumerate(xs):
                    rows_csv.append({"policy": pname, xn: float(x), yn: float(y),
                                     **{k: (bool(d[k][j2, i2]) if k in ("bottomed_out", "crashed",
                                                                         "settled")
                                            else float(d[k][j2, i2])) for k in _MAP_KEYS}})
        ctx.save_csv(f"rollouts_maps_{gname}.csv", rows_csv)

        def mean_ok(d: dict[str, np.ndarray], key: str) -> float:
            v = d[key][d["crashed"] == 0]
            return float(v.mean()) if v.size else math.nan

        map_data[gname] = {
            "shape": [len(xs), len(ys)], "x": xn, "y": yn,
            "policies": {p: {"mean_peak_over_best": mean_ok(d, "peak_over_best"),
                             "mean_rebound_height": mean_ok(d, "rebound_height"),
                             "mean_return": float(d["episode_return"].mean()),
                             "bottomed_out": int(d["bottomed_out"].sum()),
                             "crashed": int(d["crashed"].sum())} for p, d in res.items()},
        }
    n_map = sum(v["shape"][0] * v["shape"][1] for v in map_data.values())
    ctx.data["rollouts"] = {"policies": names, "notes": list(ctx.policy_notes),
                            "scenarios": [sname for sname, _ in scen], "summary": summary,
                            "maps": map_data, "episodes": (len(scen) + n_map) * len(policies),
                            "files": [f_hist] + map_files}

    pol_rows = [[f"`{p.name}`", p.kind, _safe_description(p.description)] for p in policies]
    sum_rows = [[r["scenario"], r["policy"], _num(r["peak_deceleration"]),
                 _num(r["peak_over_best"], 3), _num(r["rebound_height"]),
                 "yes" if r["bottomed_out"] else "no", "yes" if r["crashed"] else "no",
                 "yes" if r["settled"] else "no", _num(r["episode_return"], 3)] for r in summary]
    map_rows = [[g, p, _num(v["mean_peak_over_best"], 3), _num(v["mean_rebound_height"]),
                 _num(v["mean_return"], 3), f"{v['bottomed_out']} / {d['shape'][0] * d['shape'][1]}",
                 f"{v['crashed']} / {d['shape'][0] * d['shape'][1]}"]
                for g, d in map_data.items() for p, v in d["policies"].items()]
    (mx, my), (kx, ky) = (map_data[g]["shape"] for g in ("mass_gravity", "stiffness_friction"))
    notes = [f"Skipped: {n}." for n in ctx.policy_notes]
    ctx.report["rollouts"] = "\n".join([
        "## Policy rollouts",
        "",
        f"{len(policies)} policies of the environment (`vrd_gym/VRDLander-v0`), run with "
        "`vrd_gym.evaluation.run_episodes` on the vector environment at its own control and "
        "integrator steps (an agent's own training settings where its run sets them). Every "
        "rollout is deterministic (nothing drawn, no sensor noise), so each case is one landing "
        f"(seed {ROLLOUT_SEED}); an episode ends when the lander settles or at the 1.5 s limit. "
        f"Time histories: {len(scen)} scenarios (Table 2 at H = 0.5 m but for what each names) × "
        f"{len(policies)} policies = {len(scen) * len(policies)} landings. Maps: the Table 5 ranges of lander mass × gravity "
        f"on a {mx} × {my} grid and of ground stiffness × friction on a {kx} × {ky} grid (the "
        "other parameters at Table 2, H = 0.5 m; the environment's domain fixes each point's "
        f"two values), one landing per point and policy: {n_map * len(policies)} landings. "
        "Policies: `--policies` (default: "
        + ", ".join(f"`{n}`" for n in DEFAULT_ROLLOUT_POLICIES) + " and every shipped agent).",
        "",
        *([" ".join(notes), ""] if notes else []),
        _md_table(["policy", "kind", "description"], pol_rows),
        "",
        f"![rollouts]({f_hist})",
        "",
        _md_table(["scenario", "policy", "ÿ_G,max [m/s²]", "peak / best possible", "rebound [m]",
                   "bottomed out", "penetration", "settled", "return"], sum_rows),
        "",
        *[f"![rollout maps]({f})\n" for f in map_files],
        "Map means (peak / best possible and rebound over the points where the chassis does not "
        "reach the ground; return over every point):",
        "",
        _md_table(["grid", "policy", "mean peak / best", "mean rebound [m]", "mean return",
                   "bottomed out", "penetration"], map_rows),
        "",
    ])


# ============================================================================== report ==
_SECTION_FUNCS: dict[str, Callable[[Context], None]] = {
    "table2": section_table2,
    "table4": section_table4,
    "fig6": section_fig6,
    "fig8": section_fig8,
    "fig9": section_fig9,
    "fig10": section_fig10,
    "fig11": section_fig11,
    "fig12": section_fig12,
    "optimisation": section_optimisation,
    "rollouts": section_rollouts,
}


def _interpretation(ctx: Context) -> str:
    ref = ctx._cache.get("reference")
    extra = ""
    if ref is not None:
        extra = (f" Here H* = {_num(ref['H_star'], 7)} m and E_d* = {_num(ref['E_d_star'], 7)} J "
                 f"(Y_d* = {_num(ref['Y_d_star'])} m).")
    return "\n".join([
        "## How the paper is read",
        "",
        "- **One-third model.** One leg carries m/3 of the chassis (Sec 3.2); `lander_mass_kg` is "
        "the whole chassis m.",
        "- **The VRD reference (E_d*, Y_d*) of Eq 36.** The synthesised Table 2 drum (`vrd`), "
        "damped, at the drop height H* for which its chassis travels exactly the design stroke "
        "Y_d* = 0.13 m from touchdown to the inversion point; E_d* is its Eq 28. At Table 2's own "
        "H = 0.5 m the drum, synthesised for the chassis' touchdown kinetic energy alone, bottoms "
        "out in this model, and Table 4 itself fits D for every row, the VRD included." + extra,
        "- **Eqs 35-36.** Every other row fits (λ₁, H) so that Y_d = Y_d* and E_d = E_d*, with "
        "scipy's root finder (least squares as fallback); fit error = max(ε_Y, ε_E) at the "
        "solution. λ₁ is k_p (linear, preloaded with M_0 = 1 N m), M_0 (zero stiffness, Eq 27 "
        "VRD) or, for the synthesised drum, its design foot force F_c (the drum torque scales "
        "with it; reported as the drum's M_0, its torque at touchdown). λ₂ is reported as the "
        "effective drop D = H + Y_d.",
        "- **Undamped rows** fit to the same E_d*, Y_d* (one reference for the whole table); ε of "
        "an undamped row is against the undamped VRD row, as the paper prints it.",
        "- **Leg-mass rows**: m_l = 0.5, 0.2, 0.1 m_l,ref with the per-leg total m/3 + m_l held "
        "at the reference's.",
        "- **ÿ_G,max** is the largest kinematic deceleration of the chassis from touchdown to the "
        "inversion point; the theoretical best (Eq 30) is v²/(2Y_d); η_E,eff = theoretical best / "
        "ÿ_G,max.",
        "- **Figure 11 'compenetration'**: the paper's springs have no end stop, so a leg driven "
        "past its stroke turns on until the chassis meets the ground; the model's end stop "
        "catches it first. Not feasible (set to zero, as the paper does) is therefore a leg past "
        "its full stroke (`bottomed_out`) or the chassis reaching the ground (`crashed`).",
        "- Values the paper does not give take the model's defaults (leg mass at mid-length, "
        "slender-rod inertia, preload sharpness f, friction tolerance, u = 0); their effect on "
        "the reference is in the sensitivity table of Table 4.",
        "",
    ])


def _closing(ctx: Context) -> str:
    ok = [c for c in ctx.comparisons if c.reproduced]
    bad = [c for c in ctx.comparisons if not c.reproduced and math.isfinite(c.deviation)]
    lines = ["## Which numbers reproduce", "",
             f"{len(ok)} of {len(ok) + len(bad)} compared numbers are within 2 % of the paper.", ""]
    if ok:
        lines += ["Within 2 %:", "",
                  _md_table(["where", "quantity", "paper", "model", "deviation"],
                            [[c.where, c.quantity, _num(c.paper, 6), _num(c.model, 6),
                              _pct(c.deviation)] for c in ok]), ""]
    if bad:
        cats: dict[str, int] = {}
        for c in bad:
            for cat in c.reason_category.split("; "):
                cats[cat] = cats.get(cat, 0) + 1
        lines += ["Not within 2 % (the reasons are given in each section above):", "",
                  _md_table(["where", "quantity", "paper", "model", "deviation", "reason"],
                            [[c.where, c.quantity, _num(c.paper, 6), _num(c.model, 6),
                              _pct(c.deviation), c.reason_category] for c in bad]), "",
                  "Numbers naming each reason (a number may name two): "
                  + "; ".join(f"{k}: {v}" for k, v in sorted(cats.items())) + ".", ""]
    return "\n".join(lines)


def _display_path(path: str | Path) -> str:
    """A path as the report shows it: relative to the working directory, never absolute."""
    p = Path(path)
    if not p.is_absolute():
        return str(p)
    try:
        return str(p.resolve().relative_to(Path.cwd().resolve()))
    except ValueError:
        return p.name or "DIR"


def _display_argv(argv: Sequence[str]) -> list[str]:
    out, path_next = [], False
    for a in argv:
        if path_next:
            out.append(_display_path(a))
            path_next = False
            continue
        if a in ("--out", "--sample-figures"):
            path_next = True
        elif a.startswith(("--out=", "--sample-figures=")):
            k, _, v = a.partition("=")
            a = f"{k}={_display_path(v)}"
        out.append(a)
    return out


def _write_report(ctx: Context, sections: Sequence[str], wall_s: float, argv: Sequence[str]) -> None:
    s = ctx.settings
    head = [
        "# Reproduction of the paper's physics results",
        "",
        "Seriani, \"A New Mechanism for Soft Landing in Robotic Space Exploration\": the model's "
        "numbers beside the paper's. Generated by `python -m experiments.reproduce"
        + (" " + " ".join(_display_argv(argv)) if argv else "") + "`; every number of the model below is "
        "computed by that run, every number of the paper comes from "
        "`experiments/paper_values.py`.",
        "",
        f"Run: {'quick (coarse)' if s.quick else 'full'}; integrator step {s.sim_dt:g} s; "
        f"sections: {', '.join(sections)}; wall time {wall_s:.1f} s. Deviation = (model - "
        "paper) / |paper|; a number reproduces when |deviation| ≤ 2 %.",
        "",
    ]
    body = [ctx.report[k] for k in SECTIONS if k in ctx.report]
    text = "\n".join(head) + "\n" + _interpretation(ctx) + "\n" + "\n".join(body) + "\n" + _closing(ctx)
    (ctx.out / "REPORT.md").write_text(text)
    ctx.files.append("REPORT.md")


# ================================================================================ main ==
def run(sections: Sequence[str] | None = None, out: str | Path = "results/reproduction", *,
        quick: bool = False, seed: int = 1, progress: bool = True,
        policies: str | Sequence[str] | None = None,
        argv: Sequence[str] = ()) -> dict[str, Any]:
    """Run the reproduction; returns the JSON-able result (also written to results.json).

    ``policies``: the rollouts section's policies (see :func:`rollout_policies`; None for its
    default set); resolved before any section runs, so that a bad name fails at once.
    """
    sections = list(SECTIONS if not sections else sections)
    unknown = [s for s in sections if s not in SECTIONS]
    if unknown:
        raise ValueError(f"unknown section(s) {', '.join(unknown)}; valid: {', '.join(SECTIONS)}")
    sections = [s for s in SECTIONS if s in sections]
    settings = Settings.coarse(seed) if quick else Settings.full(seed)
    pols, notes = rollout_policies(policies) if "rollouts" in sections else ([], [])
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    with _Progress(progress) as prog:
        ctx = Context(settings, out, prog, policies=pols, policy_notes=notes)
        for name in sections:
            ts = time.perf_counter()
            _SECTION_FUNCS[name](ctx)
            ctx.timings[name] = time.perf_counter() - ts
        if "table4" not in ctx.data and "table4" in ctx._cache:  # fitted for a figure
            ctx.data["table4"] = ([_table4_json_row(r) for r in ctx._cache["table4"]["rows"]]
                                  + [_theoretical_row(reference(ctx))])
            ctx.data["table4_eq27"] = [_table4_json_row(r) for r in ctx._cache["table4"]["eq27"]]
    wall = time.perf_counter() - t0
    _write_report(ctx, sections, wall, argv)
    result = {
        "paper": "Seriani, A New Mechanism for Soft Landing in Robotic Space Exploration",
        "settings": {k: getattr(settings, k) for k in settings.__dataclass_fields__},
        "sections": sections, "wall_time_s": wall, "section_times_s": ctx.timings,
        **{k: v for k, v in ctx.data.items()},
        "comparisons": [c.row() for c in ctx.comparisons],
        "reproduced_within_2_percent": sum(c.reproduced for c in ctx.comparisons),
        "compared": sum(math.isfinite(c.deviation) for c in ctx.comparisons),
        "out": _display_path(out), "files": sorted(set(ctx.files)) + ["results.json"],
    }
    result = json_safe(result)
    (out / "results.json").write_text(json.dumps(result, indent=1))
    return result


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    ap = argparse.ArgumentParser(
        prog="python -m experiments.reproduce",
        description="Reproduce the paper's Tables 2 and 4, Figures 6 and 8-12 and the design "
                    "optimisation, side by side with the paper.")
    ap.add_argument("--only", default="", metavar="SECTIONS",
                    help=f"comma-separated subset of: {', '.join(SECTIONS)}")
    ap.add_argument("--out", default="results/reproduction", metavar="DIR",
                    help="output directory (default results/reproduction)")
    ap.add_argument("--json", action="store_true", help="print the result as one JSON object")
    ap.add_argument("--quick", action="store_true", help="coarse grids and step (under a minute)")
    ap.add_argument("--seed", type=int, default=1, help="seed of the optimiser (default 1)")
    ap.add_argument("--no-progress", action="store_true", help="no progress bars")
    ap.add_argument("--policies", default=None, metavar="LIST",
                    help="comma-separated policies of the rollouts section: baseline, heuristic "
                         "or shipped-agent names, model files, all, baselines, heuristics, "
                         "agents, or module:attribute (default: "
                         + ",".join(DEFAULT_ROLLOUT_POLICIES) + " and every shipped agent)")
    ap.add_argument("--sample-figures", metavar="DIR", default=None,
                    help="also copy the README's sample figures into DIR")
    args = ap.parse_args(argv)
    sections = [s.strip() for s in args.only.split(",") if s.strip()]
    try:
        result = run(sections or None, args.out, quick=args.quick, seed=args.seed,
                     progress=not args.no_progress, policies=args.policies, argv=argv)
    except ValueError as exc:
        ap.error(str(exc))
    if args.sample_figures:
        dest = Path(args.sample_figures)
        dest.mkdir(parents=True, exist_ok=True)
        for name in SAMPLE_FIGURES:
            src = Path(args.out) / name
            if src.exists():
                shutil.copyfile(src, dest / name)
    if args.json:
        sys.stdout.write(json.dumps(result) + "\n")
    else:
        print(f"wrote {Path(args.out) / 'REPORT.md'} ({result['reproduced_within_2_percent']} of "
              f"{result['compared']} compared numbers within 2 %) in {result['wall_time_s']:.1f} s",
              file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
