"""The paper's iso-energetic fits (Sec 4.2, Eqs 35-36), shared by every section that needs them.

The VRD reference defines the nominal deceleration space and energy (Y_d*, E_d*) of Eq 36: the
synthesised drum, damped, at the drop height H* at which its chassis travels exactly the design
stroke from touchdown to the inversion point (:func:`reference`). Every other row of Table 4 gets
the lambda_1 of Table 3 (k_p, M_0, or for the synthesised drum its design foot force F_c) and
the drop height that give it the same Y_d* and E_d* (:func:`fit_row`, Eq 35 as a root of the two
relative residuals of Eq 36). lambda_2 is reported as the effective drop D = H + Y_d.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy import optimize

from vrd_gym.params import LanderParams
from vrd_gym.physics.synthesis import synthesize
from vrd_gym.simulation import SimulationError, resolving_sim_dt, simulate_batch

from .. import paper_values as PV
from .context import BASE, Context

__all__ = [
    "LEG_MASS_FACTORS",
    "FitProblem",
    "FitResult",
    "RowSpec",
    "add_eps",
    "drop_for_stroke",
    "fit_batch",
    "fit_row",
    "fit_rows",
    "leg_mass_base",
    "reference",
    "row_result",
    "row_specs",
    "simulate_many",
]

#: The leg-mass rows of Table 4: m_l = factor * m_l,ref.
LEG_MASS_FACTORS: tuple[float, ...] = (0.5, 0.2, 0.1)


# ====================================================================== the reference ==
def _bracket_drop(ctx: Context, base: LanderParams, target_y: float) -> tuple[float, float]:
    lo, hi = 0.02, max(base.drop_height_m, 0.1)
    while ctx.one(base.replace(drop_height_m=hi)).Y_d < target_y:
        hi *= 1.6
        if hi > 20.0:
            raise RuntimeError("no drop height makes the reference use its design stroke")
    return lo, hi


def drop_for_stroke(ctx: Context, base: LanderParams, target_y: float) -> tuple[float, float]:
    """The drop height at which ``base`` uses exactly ``target_y`` of chassis travel, and the
    relative error left."""
    lo, hi = _bracket_drop(ctx, base, target_y)
    h = optimize.brentq(lambda x: ctx.one(base.replace(drop_height_m=x)).Y_d - target_y,
                        lo, hi, xtol=1e-15, rtol=1e-15, maxiter=200)
    y = ctx.one(base.replace(drop_height_m=h)).Y_d
    return h, abs(y - target_y) / target_y


def reference(ctx: Context) -> dict[str, Any]:
    """The VRD reference: the synthesised Table 2 drum, damped, at the drop height for which it
    uses exactly its design stroke; its E_d is E_d* of Eq 36 (cached in ``ctx``)."""
    if "reference" in ctx.cache:
        return ctx.cache["reference"]
    y_star = BASE.stroke_m
    with ctx.progress.task("reference drop height (Y_d = Y_d*)", 1) as adv:
        h_star, err = drop_for_stroke(ctx, BASE, y_star)
        adv()
    p_ref = BASE.replace(drop_height_m=h_star)
    m_ref = ctx.one(p_ref, ctx.settings.table_duration_s)
    m_table2 = ctx.one(BASE, ctx.settings.table_duration_s)  # Table 2's own drop, H = 0.5 m
    ref = {
        "params": p_ref, "metrics": m_ref, "H_star": h_star, "Y_d_star": y_star,
        "E_d_star": m_ref.E_d, "fit_error": err, "table2_drop_metrics": m_table2,
        "design": synthesize(BASE),
    }
    ctx.cache["reference"] = ref
    return ref


# ===================================================================== Table 4's rows ==
@dataclass
class RowSpec:
    """One row of Table 4: its spring, damping and leg, and what Eqs 35-36 fit as lambda_1."""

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


def leg_mass_base(factor: float, base: LanderParams = BASE) -> LanderParams:
    """m_l = factor m_l,ref with the per-leg total m/3 + m_l of ``base`` held constant (a given
    leg inertia scales with the leg's mass)."""
    ml = factor * base.leg_mass_kg
    change: dict[str, Any] = {"leg_mass_kg": ml,
                              "lander_mass_kg": 3.0 * (base.total_mass_per_leg_kg - ml)}
    if base.leg_inertia_kgm2 is not None:
        change["leg_inertia_kgm2"] = factor * base.leg_inertia_kgm2
    return base.replace(**change)


def row_specs(ref: dict[str, Any], *, eq27: bool, base: LanderParams = BASE) -> list[RowSpec]:
    """The rows of Table 4 (synthesised drum), or the Eq 27 variant of its VRD rows, built on
    ``base`` (Table 2 by default) with the reference ``ref``."""
    e_star = ref["E_d_star"]
    dbeta = base.stroke_angle_rad
    fc = base.design_foot_force_N
    design = ref["design"]
    specs: list[RowSpec] = []
    if not eq27:
        for damped in (True, False):
            tag = "damped" if damped else "undamped"
            b = base.replace(damped=damped)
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
        for f in LEG_MASS_FACTORS:
            specs.append(RowSpec(f"vrd-leg-{f}", f"vrd (m_l = {f} m_l,ref)",
                                 f"VRD (m_l = {f} m_l,ref)", True, "vrd", f, "M_0",
                                 "design_foot_force_N", leg_mass_base(f, base), fc,
                                 paper_key=f"vrd-leg-{f}"))
        return specs
    for damped in (True, False):
        tag = "damped" if damped else "undamped"
        b = base.replace(damped=damped, spring_model="vrd-eq27")
        specs.append(RowSpec(f"vrd-eq27-{tag}", "vrd-eq27", "VRD, Eq 27 (ref.)", damped,
                             "vrd-eq27", 1.0, "M_0", "spring_preload_Nm", b,
                             design.eq27_preload_Nm, paper_key=f"vrd-{tag}"))
    for f in LEG_MASS_FACTORS:
        specs.append(RowSpec(f"vrd-eq27-leg-{f}", f"vrd-eq27 (m_l = {f} m_l,ref)",
                             f"VRD, Eq 27 (m_l = {f} m_l,ref)", True, "vrd-eq27", f, "M_0",
                             "spring_preload_Nm",
                             leg_mass_base(f, base).replace(spring_model="vrd-eq27"),
                             design.eq27_preload_Nm, paper_key=f"vrd-leg-{f}"))
    return specs


def fit_row(ctx: Context, spec: RowSpec, y_star: float, e_star: float,
            h0: float) -> dict[str, Any]:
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


def row_result(ctx: Context, spec: RowSpec, p: LanderParams, fit: dict[str, Any]) -> dict[str, Any]:
    """The fitted row simulated over the table's window (rebound included)."""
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
        "peak_deceleration": m.peak_deceleration_stroke,
        "peak_deceleration_run": m.peak_deceleration,
        "theoretical_best": m.theoretical_best, "eta_E_eff": m.eta_E_eff,
        "rebound_height": m.rebound_height, "bottomed_out": m.bottomed_out, "crashed": m.crashed,
        "deceleration_time": m.deceleration_time, "params": p, "metrics": m,
    }


def fit_rows(ctx: Context, specs: list[RowSpec], y_star: float, e_star: float, h0: float,
             description: str, ref: dict[str, Any] | None = None) -> list[dict[str, Any]]:
    """Every row of ``specs`` fitted (the unfitted one is the reference ``ref``, by default the
    model's :func:`reference`)."""
    rows = []
    with ctx.progress.task(description, len(specs)) as adv:
        for spec in specs:
            if spec.fitted:
                fit = fit_row(ctx, spec, y_star, e_star, h0)
                p = spec.make(*fit["x"])
            else:
                r = reference(ctx) if ref is None else ref
                p = r["params"]
                fit = {"fit_error": r["fit_error"], "method": "reference (brentq on H)",
                       "nfev": 0}
            rows.append(row_result(ctx, spec, p, fit))
            adv()
    return rows


def add_eps(rows: list[dict[str, Any]], refs: dict[bool, dict[str, Any]]) -> None:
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


# ====================================================================== batched fits ==
# The same Eqs 35-36 for many rows at once (the calibration fits thousands): a damped Newton
# iteration per row with forward-difference Jacobians, every row's simulations of an iteration
# in one batched kernel call.
@dataclass(frozen=True)
class FitProblem:
    """One row to fit: ``field`` (a LanderParams field, lambda_1) and the drop height so that
    Y_d = ``y_star`` and E_d = ``e_star``; with ``field`` None the drop height alone, so that
    Y_d = ``y_star`` (the reference)."""

    base: LanderParams
    field: str | None
    y_star: float
    e_star: float
    lambda1: float  # the starting lambda_1 (ignored when field is None)
    drop_height_m: float  # the starting H
    dr_dlambda: tuple[float, float] | None = None  # a first guess of the Jacobian's lambda column

    def make(self, lam: float, h: float) -> LanderParams | None:
        """The row at (lambda_1, H), None where that is not a valid lander."""
        change: dict[str, Any] = {"drop_height_m": float(h)}
        if self.field is not None:
            change[self.field] = float(lam)
        try:
            p = self.base.replace(**change)
        except ValueError:
            return None
        # the synthesis' own condition (Eq 9's preload not negative): the spring must hold the
        # stroke's energy F_c Y_d, checked here so that a batch does not stop at the synthesis
        holds = p.design_foot_force_N * p.stroke_m <= p.spring_max_force_N**2 / (
            2.0 * p.spring_stiffness_N_per_m)
        return p if p.spring_model != "vrd" or holds else None


@dataclass(frozen=True)
class FitResult:
    """A fitted row: its parameters and metrics (None where the fit failed), max(eps_Y, eps_E)
    of Eq 36 at the solution, and the Newton iterations it took."""

    params: LanderParams | None
    metrics: Any
    error: float
    iterations: int
    dr_dlambda: tuple[float, float] | None = None  # the Jacobian's lambda column at the end


def simulate_many(params: Sequence[LanderParams | None], *, sim_dt: float, duration_s: float,
                  chunk: int = 4096) -> list[Any]:
    """Metrics of every lander (None for a None entry or a lander whose state went non-finite),
    in batched kernel calls of up to ``chunk`` landers, at ``sim_dt`` or, for a lander whose
    stiffest vibration needs it, a step halved until it resolves it (``resolving_sim_dt``)."""
    out: list[Any] = [None] * len(params)
    idx = [i for i, p in enumerate(params) if p is not None]
    steps: dict[float, list[int]] = {}
    for i in idx:
        p = params[i]
        if p is None:  # idx holds the given ones only
            continue
        steps.setdefault(resolving_sim_dt(p, sim_dt), []).append(i)

    def run(part: list[int], dt: float) -> None:
        try:
            ms = simulate_batch([params[i] for i in part], sim_dt=dt, duration_s=duration_s)
        except SimulationError:
            if len(part) == 1:  # this lander alone went non-finite
                return
            half = len(part) // 2
            run(part[:half], dt)
            run(part[half:], dt)
            return
        for i, m in zip(part, ms, strict=True):
            out[i] = m

    for dt, group in steps.items():
        for k in range(0, len(group), chunk):
            run(group[k:k + chunk], dt)
    return out


def _residuals(problems: Sequence[FitProblem], metrics: Sequence[Any]) -> np.ndarray:
    """(n, 2): the signed relative residuals of Eq 36 (NaN where a drop failed or did not reach
    its inversion point; the E column 0 for a drop-height-only problem)."""
    r = np.full((len(problems), 2), np.nan)
    for i, (pr, m) in enumerate(zip(problems, metrics, strict=True)):
        if m is None or not m.inverted:
            continue
        r[i, 0] = (m.Y_d - pr.y_star) / pr.y_star
        r[i, 1] = 0.0 if pr.field is None else (m.E_d - pr.e_star) / pr.e_star
    return r


def fit_batch(problems: Sequence[FitProblem], *, sim_dt: float, duration_s: float,
              tol: float = 1e-9, max_iter: int = 25, rel_step: float = 1e-7,
              max_halvings: int = 6, chunk: int = 4096) -> list[FitResult]:
    """Eqs 35-36 for every problem at once, by Newton's method on the residuals of Eq 36 until
    max(eps_Y, eps_E) < ``tol``.

    Every point is simulated with a twin at H (1 + ``rel_step``), which gives the Jacobian's H
    column by forward differences; the lambda_1 column comes from a forward difference at the
    start (and after a rejected step) and is then updated along the steps (a secant update), so
    that a point costs one drum synthesis where lambda_1 is the drum's design force (a problem
    may bring a first guess of that column, e.g. from a neighbouring solution). Each step
    is limited to half of each unknown and halved until the residual's norm falls (at most
    ``max_halvings`` times). A row whose drops fail or that stalls keeps its best point; its
    error says how far it got (inf where it never had a valid point).
    """
    n = len(problems)
    if n == 0:
        return []
    two = np.array([p.field is not None for p in problems])
    x = np.array([[p.lambda1 if p.field is not None else 1.0, p.drop_height_m]
                  for p in problems], dtype=float)

    def evaluate(which: np.ndarray, xs: np.ndarray) -> tuple[list[Any], np.ndarray, np.ndarray]:
        """Metrics, residuals and dr/dH at the points ``xs`` of the problems ``which``."""
        pts: list[LanderParams | None] = []
        dh = rel_step * np.abs(xs[:, 1])
        for j, i in enumerate(which):  # the twin right after its point: one synthesis for both
            pts += [problems[i].make(xs[j, 0], xs[j, 1]),
                    problems[i].make(xs[j, 0], xs[j, 1] + dh[j])]
        ms = simulate_many(pts, sim_dt=sim_dt, duration_s=duration_s, chunk=chunk)
        sub = [problems[i] for i in which]
        r0, r1 = _residuals(sub, ms[0::2]), _residuals(sub, ms[1::2])
        return ms[0::2], r0, (r1 - r0) / dh[:, None]

    def lambda_column(which: np.ndarray) -> np.ndarray:
        """dr/dlambda_1 by a forward difference at the current points of ``which``."""
        dl = rel_step * np.maximum(np.abs(x[which, 0]), 1e-6)
        pts = [problems[i].make(x[i, 0] + dl[j], x[i, 1]) for j, i in enumerate(which)]
        ms = simulate_many(pts, sim_dt=sim_dt, duration_s=duration_s, chunk=chunk)
        return (_residuals([problems[i] for i in which], ms) - r[which]) / dl[:, None]

    everyone = np.arange(n)
    metrics, r, col_h = evaluate(everyone, x)
    col_l = np.array([p.dr_dlambda if p.dr_dlambda is not None else (0.0, 0.0)
                      for p in problems], dtype=float)
    # rows whose lambda_1 column must be differenced (again)
    stale = two & np.array([p.dr_dlambda is None for p in problems])
    norm = np.where(np.isfinite(r).all(1), np.sqrt((r**2).sum(1)), np.inf)
    err = np.where(np.isfinite(norm), np.abs(r).max(1), np.inf)
    active = np.isfinite(err) & (err >= tol)
    iterations = np.zeros(n, dtype=int)
    fresh = ~two  # the Jacobian was differenced at the current point (H only: always)
    for _ in range(max_iter):
        fd = np.flatnonzero(active & stale)
        if fd.size:
            col_l[fd] = lambda_column(fd)
            stale[fd] = False
            fresh[fd] = True
        idx = np.flatnonzero(active)
        if idx.size == 0:
            break
        iterations[idx] += 1
        step = np.zeros((idx.size, 2))
        ok = np.isfinite(col_h[idx]).all(1) & np.isfinite(col_l[idx]).all(1)
        for k, i in enumerate(idx):
            if not ok[k]:
                continue
            if two[i]:
                jac = np.column_stack([col_l[i], col_h[i]])
                if abs(np.linalg.det(jac)) < 1e-300:
                    ok[k] = False
                    continue
                step[k] = np.linalg.solve(jac, -r[i])
            elif col_h[i, 0] != 0.0:
                step[k, 1] = -r[i, 0] / col_h[i, 0]
            else:
                ok[k] = False
        # at most half of each unknown per step (keeps lambda_1 and H positive)
        limit = 0.5 * np.abs(x[idx])
        scale = np.min(np.where(np.abs(step) > limit, limit / np.maximum(np.abs(step), 1e-300),
                                1.0), axis=1)
        step *= scale[:, None]
        trying = ok.copy()
        halved = np.zeros(idx.size, dtype=bool)
        t = 1.0
        for _ in range(max_halvings + 1):
            tk = np.flatnonzero(trying)
            if tk.size == 0:
                break
            rows = idx[tk]
            xt = x[rows] + t * step[tk]
            mt, rt, ht = evaluate(rows, xt)
            nt = np.where(np.isfinite(rt).all(1) & np.isfinite(ht).all(1),
                          np.sqrt((rt**2).sum(1)), np.inf)
            for j in np.flatnonzero(nt < norm[rows]):
                i, k = rows[j], tk[j]
                dl, dh = xt[j] - x[i]
                if two[i] and not halved[k] and dl != 0.0:  # secant along the step
                    col_l[i] = (rt[j] - r[i] - 0.5 * (col_h[i] + ht[j]) * dh) / dl
                    fresh[i] = False
                elif two[i]:
                    stale[i] = True
                x[i], r[i], col_h[i], norm[i], metrics[i] = xt[j], rt[j], ht[j], nt[j], mt[j]
                err[i] = np.abs(rt[j]).max()
                trying[k] = False
            halved[trying] = True
            t *= 0.5
        # no step, or no step that lowered the residual: with a secant Jacobian, difference it
        # afresh and try again; with a fresh one, the row has stalled
        failed = idx[~ok | trying]
        retry = failed[~fresh[failed]]
        stale[retry] = True
        active[failed[fresh[failed]]] = False
        active &= err >= tol
    results = []
    for i, pr in enumerate(problems):
        p = pr.make(x[i, 0], x[i, 1]) if np.isfinite(err[i]) else None
        results.append(FitResult(p, metrics[i] if p is not None else None, float(err[i]),
                                 int(iterations[i]),
                                 (float(col_l[i, 0]), float(col_l[i, 1])) if two[i] else None))
    return results
