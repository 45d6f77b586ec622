"""Calibration: can any reading of what the paper leaves unstated give its Table 4?

Table 4's peak decelerations come from the light leg striking the ground in the first
milliseconds (see the ``table4`` section), so they depend on model values the paper does not
give. This section names each of them with a physically defensible range, measures what each
does to Table 4 (a one-at-a-time study), fits those that matter to Table 4 and asks which
rankings of the damped designs the defensible space allows.

The values the paper does not give (:data:`UNSTATED`; the model's defaults in brackets):

* ``a/s``, where the leg's mass sits along it (0.5, mid-length), range [0.2, 0.8]: the leg
  carries the leg pulley FRP2 at the hinge and the foot at the far end, so its centre of mass
  may sit either side of mid-length, but within the inner or outer fifth most of its 20 g would
  have to be one lump at one end.
* ``kappa = I_Q / (m_l a (s - a))``, the leg's inertia about its centre of mass (1/3, a
  slender rod), range [0.1, 1]: ``m_l a (s - a)`` is the largest inertia a body of length s
  with its centre of mass at a can have (all its mass at the two ends, kappa = 1); a uniform rod
  at mid-length has kappa = 1/3; kappa = 0.1 is a leg whose mass is packed into the middle half
  of its length, as little as a tube from hinge to foot allows.
* ``f``, the sharpness of the preload of Eqs 26-27 (500 /rad), range [50, 5000] /rad, scaled
  logarithmically: the preload reaches 90 % at tan(0.45 pi) / f, from 7.2 deg (a fifth of the
  39 deg stroke: below that the spring is no longer the bi-elastic one of Fig 8a) to 0.07 deg
  (stiffer than a cable and pulley train held against a rest stop can be).
* ``u`` of Eqs 5 and 10 (0 deg), range [-8, 18] deg: an offset of the leg's end angle phi + u.
  Below -9.1 deg Eq 5 has no solution for Table 2's stroke; above 18 deg the leg would end its
  stroke within 2 deg of the horizontal. Table 2's printed M_0 = 2.3022 N m equals the drum's
  torque at touchdown, F_c s cos(theta_0), for u = 15.5 deg (at u = 0 it is 1.48 N m).
* ``v_mu,tol``, the friction tolerance of Eq 24 (0.01 m/s), range [0.001, 0.1] m/s: from a
  band far below any sliding speed of the foot to one near the foot's slowest ones.
* ``k_end`` and ``c_end``, the end stop beyond the full stroke, which the paper does not model
  (300 N m/rad, 0.1 N m s/rad), ranges [30, 3000] N m/rad and [0.01, 1] N m s/rad, both scaled
  logarithmically: from a soft rubber bumper to a metal stop.
* The ground contact: Table 2 gives k_gd, c_gd and mu_gd; what it does not give is the contact
  law's form, which is fixed by the physics (a ground that pushes and never pulls, damping only
  in contact) and the foot's shape (a point). Neither is a number to fit.

Two printed values whose units are misprinted (the hinge damping c in "Ns/m", the ground
damping c_gd in "Nms") are kept at their printed numbers and only shown in the sensitivity
study (x 1/3 and x 3), as is one reading the paper leaves open: whether Table 4's "damping: no"
switches off the hinge damper alone (the model's reading) or the ground's damping as well
(:data:`READINGS`).

Each candidate set of values runs the paper's own procedure (Sec 4.2): the VRD reference is
refitted to its design stroke (its H*, hence its E_d*), then every other row of Table 4 is
fitted with Eqs 35-36 (lambda_1 and the drop height, to Y_d* and that E_d*), all candidates'
rows together in batched kernel calls (:func:`experiments.reproduce.fit.fit_batch`).

The objective (:func:`objective`) is the weighted root mean square of the relative residuals
(model - paper) / paper over the Table 4 rows used: the peak deceleration with weight 1, and
eta_E,eff and D with weight 1/4 each (the paper's eta_E,eff does not follow from its own peaks
as Eq 4 reads, and D is set by E_d* more than by the unstated values). A candidate with a row
that cannot be fitted (the drum's spring cannot hold the energy, or the fit stalls) scores
10 plus the share of its failed rows. The fit is scipy's differential evolution (seeded),
started from the model's defaults among its population, over the values the sensitivity study
finds to move a Table 4 peak by more than :data:`SENSITIVITY_THRESHOLD`, for each reading; the
held-out check refits without the leg-mass rows and predicts them. The rankings the space
allows come from a scrambled Sobol sample (seeded) and a differential-evolution search for the
largest margin of the VRD over the other damped designs.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy import optimize
from scipy.stats import qmc

from vrd_gym.params import LanderParams

from .. import paper_values as PV
from . import style
from .context import BASE, Context
from .fit import LEG_MASS_FACTORS, FitProblem, FitResult, fit_batch, row_specs
from .markdown import md_table, num, pct

__all__ = [
    "DAMPED_KEYS",
    "KEYS",
    "READINGS",
    "SENSITIVITY_THRESHOLD",
    "UNSTATED",
    "WEIGHTS",
    "Evaluator",
    "Unstated",
    "compute",
    "describe",
    "objective",
    "params_at",
    "plot",
    "section",
]


# ==================================================================== the unstated values ==
@dataclass(frozen=True)
class Unstated:
    """A model value the paper does not give: its range, its default and why."""

    key: str
    symbol: str  # as the report prints it
    meaning: str
    unit: str  # "" for a ratio
    low: float
    high: float
    default: float
    log: bool  # sampled and fitted on a logarithmic scale
    reason: str

    def to_unit(self, v: float) -> float:
        """The value as a coordinate of the search space (log10 where ``log``)."""
        return math.log10(v) if self.log else v

    def from_unit(self, x: float) -> float:
        return 10.0**x if self.log else float(x)

    @property
    def bounds(self) -> tuple[float, float]:
        return (self.to_unit(self.low), self.to_unit(self.high))


_ROD_KAPPA = 1.0 / 3.0  # a uniform rod at mid-length: I_Q = m_l s^2 / 12 = m_l a (s - a) / 3

#: Every model value the paper does not give that could move Table 4 (see the module docstring).
UNSTATED: tuple[Unstated, ...] = (
    Unstated("leg_mass_position", "a/s", "the leg's mass position along it, hinge 0 to foot 1",
             "",
             0.2, 0.8, BASE.leg_mass_position, False,
             "the leg carries the leg pulley at the hinge and the foot at the far end; within "
             "the inner or outer fifth most of its mass would be one lump at one end"),
    Unstated("leg_inertia_ratio", "κ", "the leg's inertia I_Q about its centre of mass over "
             "m_l a (s - a)", "", 0.1, 1.0, _ROD_KAPPA, False,
             "m_l a (s - a) is the largest inertia a body of length s with its centre of mass "
             "at a can have (κ = 1, mass at both ends); a uniform rod has κ = 1/3; κ = 0.1 packs "
             "the mass into the middle half of the leg"),
    Unstated("preload_sharpness", "f", "the preload's sharpness of Eqs 26-27", "1/rad", 50.0,
             5000.0,
             BASE.preload_sharpness_per_rad, True,
             "the preload reaches 90 % within 7.2° (a fifth of the stroke; softer is no longer "
             "Fig 8a's bi-elastic spring) to 0.07° (stiffer than a cable train on a rest stop)"),
    Unstated("u", "u", "the end angle's offset of Eqs 5 and 10", "deg", -8.0, 18.0,
             BASE.u_deg, False,
             "an offset of the end angle φ + u: below -9.1° Eq 5 has no solution, above 18° the "
             "leg ends its stroke within 2° of the horizontal; Table 2's M_0 = 2.3022 N m is "
             "the drum torque at touchdown for u = 15.5°"),
    Unstated("friction_tolerance", "v_μ,tol", "the friction tolerance of Eq 24", "m/s", 0.001,
             0.1,
             BASE.friction_velocity_tolerance_m_s, True,
             "from a band far below any sliding speed of the foot to one near its slowest"),
    Unstated("end_stop_stiffness", "k_end", "the end stop's stiffness", "N m/rad", 30.0,
             3000.0,
             BASE.end_stop_stiffness_Nm_per_rad, True,
             "the paper models no end stop: from a soft rubber bumper to a metal stop"),
    Unstated("end_stop_damping", "c_end", "the end stop's damping", "N m s/rad", 0.01, 1.0,
             BASE.end_stop_damping_Nms_per_rad, True,
             "as k_end: a lightly to a strongly damped bumper"),
)
_BY_KEY = {u.key: u for u in UNSTATED}

#: Printed values with misprinted units: in the sensitivity study only (factor, LanderParams).
PRINTED: tuple[tuple[str, str, str], ...] = (
    ("hinge_damping", "c (printed 0.010 Ns/m)", "hinge_damping_Nms_per_rad"),
    ("ground_damping", "c_gd (printed 0.400 Nms)", "ground_damping_Ns_per_m"),
)
PRINTED_FACTORS = (1.0 / 3.0, 3.0)

#: What Table 4's undamped rows switch off.
READINGS: dict[str, str] = {
    "hinge": "the hinge damper alone, the model's reading",
    "hinge+ground": "the hinge damper and the ground's damping",
}

#: Weights of the relative residuals in :func:`objective`.
WEIGHTS: dict[str, float] = {"peak_deceleration": 1.0, "eta_E_eff": 0.25, "D": 0.25}

#: A value enters the fit when one end of its range moves a Table 4 peak by more than this.
SENSITIVITY_THRESHOLD = 0.01

#: Table 4's rows in the printed order, the damped designs of the ranking, the leg-mass rows.
KEYS: tuple[str, ...] = tuple(str(r["key"]) for r in PV.TABLE4)
DAMPED_KEYS: tuple[str, ...] = ("vrd-damped", "preloaded-damped", "zero-stiffness-damped",
                                "linear-damped")
LEG_KEYS: tuple[str, ...] = tuple(f"vrd-leg-{f}" for f in LEG_MASS_FACTORS)
_PAPER = {str(r["key"]): r for r in PV.TABLE4}
_DESIGN = {"vrd-damped": "VRD", "preloaded-damped": "preloaded",
           "zero-stiffness-damped": "zero-stiffness", "linear-damped": "linear"}


def params_at(values: Mapping[str, float]) -> LanderParams:
    """Table 2 with the unstated ``values`` (keys of :data:`UNSTATED`, the rest at their
    defaults); the leg inertia is kappa m_l a (s - a). Raises ValueError outside the model."""
    v = {u.key: u.default for u in UNSTATED} | dict(values)
    s, p = BASE.leg_length_m, v["leg_mass_position"]
    return BASE.replace(
        leg_mass_position=p,
        leg_inertia_kgm2=v["leg_inertia_ratio"] * BASE.leg_mass_kg * p * (1.0 - p) * s * s,
        preload_sharpness_per_rad=v["preload_sharpness"], u_deg=v["u"],
        friction_velocity_tolerance_m_s=v["friction_tolerance"],
        end_stop_stiffness_Nm_per_rad=v["end_stop_stiffness"],
        end_stop_damping_Nms_per_rad=v["end_stop_damping"])


# ========================================================================= evaluation ==
class Evaluator:
    """Table 4 for many candidate models at once, by the paper's procedure.

    :meth:`table4` fits each candidate's reference (H* so that Y_d = Y_d*) and then the rows
    asked for (Eqs 35-36 to that Y_d*, E_d*), every candidate's rows in the same batched calls,
    each undamped row once per reading of :data:`READINGS` asked for (the damped rows are the
    same under both). The starting points are the default model's solution, scaled by the
    candidate's E_d* and H* (and its Jacobian's lambda_1 column, the first guess of the fit's).
    """

    def __init__(self, *, sim_dt: float, window_s: float, tol: float = 1e-7):
        self.sim_dt, self.window_s, self.tol = sim_dt, window_s, tol
        self.evaluations = 0  # candidate models evaluated
        self._ref0: tuple[float, float] = (BASE.drop_height_m, 1.0)
        self._start: dict[tuple[str, str], tuple[float, float, Any]] | None = None
        out = self._fit([BASE], KEYS, tuple(READINGS), tol)[0]
        if out is None:
            raise RuntimeError("the default model's reference cannot be fitted")
        ref = out["hinge"]["vrd-damped"]
        if ref.params is None or ref.metrics is None:
            raise RuntimeError("the default model's reference fit has no parameters")
        start = {}
        for reading, rows in out.items():
            for spec in row_specs({"E_d_star": ref.metrics.E_d, "design": None}, eq27=False):
                r = rows[spec.key]
                if not r.error < 1e-6:
                    raise RuntimeError(f"the default model's row {spec.key} cannot be fitted")
                if spec.fitted and r.params is not None:
                    start[(reading, spec.key)] = (float(getattr(r.params, spec.fit_field)),
                                                  r.params.drop_height_m, r.dr_dlambda)
        self._start, self._ref0 = start, (ref.params.drop_height_m, ref.metrics.E_d)

    @staticmethod
    def _row_base(b: LanderParams, damped: bool, reading: str) -> LanderParams:
        if not damped and reading == "hinge+ground":
            return b.replace(ground_damping_Ns_per_m=0.0)
        return b

    def _fit(self, bases: Sequence[LanderParams | None], keys: Sequence[str],
             readings: Sequence[str], tol: float) -> list[dict[str, dict[str, FitResult]] | None]:
        h0, e0 = self._ref0
        valid = [(i, b) for i, b in enumerate(bases) if b is not None]
        refs = fit_batch([FitProblem(b, None, b.stroke_m, 0.0, 1.0, h0) for _, b in valid],
                         sim_dt=self.sim_dt, duration_s=self.window_s, tol=tol)
        problems, owner = [], []
        for (i, b), ref in zip(valid, refs, strict=True):
            if ref.params is None or ref.metrics is None or ref.error > 1e-6:
                continue
            e_star, h_star = ref.metrics.E_d, ref.params.drop_height_m
            for spec in row_specs({"E_d_star": e_star, "design": None}, eq27=False, base=b):
                if not spec.fitted or spec.key not in keys:
                    continue
                for reading in (readings if not spec.damped else readings[:1]):
                    lam, h, col = spec.lambda1_guess, h_star, None
                    if self._start is not None:
                        lam, h, col = self._start[(reading, spec.key)]
                        c = e_star / e0  # lambda_1 scales with the energy, its column inversely
                        lam, h = lam * c, h * h_star / h0
                        col = None if col is None else (col[0] / c, col[1] / c)
                    problems.append(FitProblem(self._row_base(spec.base, spec.damped, reading),
                                               spec.fit_field, b.stroke_m, e_star, lam, h, col))
                    owner.append((i, spec.key, spec.damped, reading))
        fits = fit_batch(problems, sim_dt=self.sim_dt, duration_s=self.window_s, tol=tol)
        out: list[dict[str, dict[str, FitResult]] | None] = [None] * len(bases)
        for (i, _), ref in zip(valid, refs, strict=True):
            out[i] = {rd: {"vrd-damped": ref} for rd in readings}
        for (i, key, damped, reading), r in zip(owner, fits, strict=True):
            per = out[i]
            if per is None:  # set above for every valid base
                raise RuntimeError(f"base {i} has no reference fit")
            for rd in (readings if damped else (reading,)):
                per[rd][key] = r
        return out

    def table4(self, values: Sequence[Mapping[str, float]], keys: Sequence[str] = KEYS,
               readings: Sequence[str] = ("hinge",), tol: float | None = None,
               printed: Mapping[str, float] | None = None,
               ) -> list[dict[str, dict[str, FitResult]] | None]:
        """Per candidate (None where its values are not a valid lander): per reading, the rows
        ``keys``. ``printed`` changes printed values of Table 2 (the sensitivity study)."""
        for rd in readings:
            if rd not in READINGS:
                raise ValueError(f"reading = {rd!r} is not one of {', '.join(READINGS)}")
        bases: list[LanderParams | None] = []
        for v in values:
            try:
                p = params_at(v)
                bases.append(p.replace(**printed) if printed else p)
            except ValueError:
                bases.append(None)
        self.evaluations += len(bases)
        return self._fit(bases, keys, readings, self.tol if tol is None else tol)


def _ok(r: FitResult | None) -> bool:
    return r is not None and r.metrics is not None and r.error < 1e-6


def objective(rows: Mapping[str, FitResult] | None, keys: Sequence[str]) -> float:
    """Weighted RMS of the relative residuals against Table 4 over ``keys`` (see
    :data:`WEIGHTS`); 10 plus the share of rows that could not be fitted, if any."""
    if rows is None:
        return 11.0
    failed = sum(not _ok(rows.get(k)) for k in keys)
    if failed:
        return 10.0 + failed / len(keys)
    total = 0.0
    for k in keys:
        m, p = rows[k].metrics, _PAPER[k]
        model = {"peak_deceleration": m.peak_deceleration_stroke, "eta_E_eff": m.eta_E_eff,
                 "D": m.D}
        paper = {"peak_deceleration": p["peak_deceleration"], "eta_E_eff": p["eta_E_eff"],
                 "D": p["lambda2"]}
        total += sum(w * (model[q] / float(paper[q]) - 1.0) ** 2 for q, w in WEIGHTS.items())
    return math.sqrt(total / (len(keys) * sum(WEIGHTS.values())))


def _ranking(rows: Mapping[str, FitResult] | None) -> list[str] | None:
    """The damped designs from the lowest peak to the highest (None if one is missing)."""
    if rows is None or not all(_ok(rows.get(k)) for k in DAMPED_KEYS):
        return None
    return sorted(DAMPED_KEYS, key=lambda k: rows[k].metrics.peak_deceleration_stroke)


def _margin(rows: Mapping[str, FitResult] | None) -> float:
    """(lowest other damped peak - VRD peak) / VRD peak: positive where the VRD is best."""
    if rows is None or not all(_ok(rows.get(k)) for k in DAMPED_KEYS):
        return math.nan
    vrd = rows["vrd-damped"].metrics.peak_deceleration_stroke
    other = min(rows[k].metrics.peak_deceleration_stroke for k in DAMPED_KEYS[1:])
    return (other - vrd) / vrd


def _paper_ranking() -> list[str]:
    return sorted(DAMPED_KEYS, key=lambda k: float(_PAPER[k]["peak_deceleration"]))


def _names(ranking: Sequence[str] | None) -> str:
    return " < ".join(_DESIGN[k] for k in ranking) if ranking else "—"


# ======================================================================== the searches ==
class _Objective:
    """``score(rows)`` of the candidates at points of the search space over ``params`` (the
    others at their defaults), counting the candidate models evaluated."""

    def __init__(self, ev: Evaluator, params: Sequence[Unstated], score: Callable[[Any], float],
                 keys: Sequence[str], reading: str):
        self.ev, self.params, self.score, self.keys, self.reading = ev, params, score, keys, reading
        self.bounds = [u.bounds for u in params]
        self.count = 0

    def values(self, x: np.ndarray) -> dict[str, float]:
        return {u.key: u.from_unit(float(c)) for u, c in zip(self.params, x, strict=True)}

    def point(self, values: Mapping[str, float]) -> np.ndarray:
        return np.array([u.to_unit(values[u.key]) for u in self.params])

    def __call__(self, xs: np.ndarray) -> np.ndarray:
        """(len(params), S) points -> (S,) scores (differential evolution's vectorised form)."""
        xs = xs.reshape(len(self.params), -1)
        self.count += xs.shape[1]
        outs = self.ev.table4([self.values(x) for x in xs.T], self.keys, (self.reading,))
        return np.array([self.score(o[self.reading] if o else None) for o in outs])

    def polish(self, x: np.ndarray, maxfev: int) -> tuple[np.ndarray, float]:
        """scipy's Nelder-Mead from ``x`` within the bounds, at most ``maxfev`` evaluations."""
        res = optimize.minimize(lambda z: float(self(np.asarray(z)[:, None])[0]), x,
                                method="Nelder-Mead", bounds=self.bounds,
                                options={"maxfev": maxfev, "xatol": 1e-4, "fatol": 1e-6})
        return np.asarray(res.x), float(res.fun)


def _search(ev: Evaluator, params: Sequence[Unstated], score: Callable[[Any], float],
            keys: Sequence[str], reading: str, *, popsize: int, maxiter: int, polish: int,
            seed: int, starts: Sequence[Mapping[str, float]] = (),
            advance: Callable[..., None]) -> dict[str, Any]:
    """Minimise ``score(rows)`` over ``params`` (the others at their defaults): scipy's
    differential evolution, the defaults in its first population, then scipy's Nelder-Mead
    (at most ``polish`` evaluations, within the bounds) from the best of its result and
    ``starts``."""
    f = _Objective(ev, params, score, keys, reading)
    history: list[float] = []

    def cb(intermediate_result: Any) -> None:
        history.append(float(intermediate_result.fun))
        advance()

    t0 = time.perf_counter()
    res = optimize.differential_evolution(
        f, f.bounds, rng=seed, popsize=popsize, maxiter=maxiter, tol=1e-6, polish=False,
        vectorized=True, updating="deferred", init="latinhypercube", callback=cb,
        x0=f.point({u.key: u.default for u in params}))
    x, fx = np.asarray(res.x), float(res.fun)
    population = [f.values(p) | {"objective": float(e)}
                  for p, e in zip(res.population, res.population_energies, strict=True)]
    if starts:
        fs = f(np.array([f.point(v) for v in starts]).T)
        if fs.min() < fx:
            x, fx = f.point(starts[int(fs.argmin())]), float(fs.min())
    polished = None
    if polish > 0:
        xp, polished = f.polish(x, polish)
        if polished < fx:
            x, fx = xp, polished
    advance()
    return {"values": f.values(x), "score": fx, "nfev": f.count, "nit": int(res.nit),
            "de_score": float(res.fun), "polished_score": polished, "history": history,
            "wall_s": time.perf_counter() - t0, "message": str(res.message),
            "population": population, "fitted": [u.key for u in params], "reading": reading}


def _sensitivity(ev: Evaluator, advance: Callable[..., None]) -> dict[str, Any]:
    """Every unstated value at both ends of its range and the printed c, c_gd at x 1/3 and x 3,
    one at a time, under both readings: each case's Table 4 peaks and damped ranking."""
    cases: list[tuple[str, str, dict[str, float], dict[str, float]]] = [
        ("default", "the model's defaults", {}, {})]
    for u in UNSTATED:
        for v in (u.low, u.high):
            cases.append((u.key, f"{u.symbol} = {num(v, 3)} {u.unit}".strip(), {u.key: v}, {}))
    for key, label, field in PRINTED:
        for fac in PRINTED_FACTORS:
            cases.append((key, f"{label} × {num(fac, 2)}", {},
                          {field: fac * float(getattr(BASE, field))}))
    results = [ev.table4([vals], KEYS, tuple(READINGS), printed=printed)[0] if printed else None
               for _, _, vals, printed in cases]
    plain = [i for i, c in enumerate(cases) if not c[3]]
    for i, r in zip(plain, ev.table4([cases[i][2] for i in plain], KEYS, tuple(READINGS)),
                    strict=True):
        results[i] = r
    advance()
    out: dict[str, Any] = {"cases": [], "selected": {}}
    for reading in READINGS:
        default = results[0][reading]  # type: ignore[index]
        moved: dict[str, bool] = {}
        for (key, label, vals, printed), res in zip(cases, results, strict=True):
            r = res[reading] if res else None
            peaks = {k: (r[k].metrics.peak_deceleration_stroke if r and _ok(r.get(k)) else None)
                     for k in KEYS}
            change = [abs(peaks[k] / default[k].metrics.peak_deceleration_stroke - 1.0)
                      for k in KEYS if peaks[k] is not None]
            failed = [k for k in KEYS if peaks[k] is None]
            big = bool(failed) or (max(change) if change else 0.0) > SENSITIVITY_THRESHOLD
            if key in _BY_KEY:
                moved[key] = moved.get(key, False) or big
            out["cases"].append({
                "reading": reading, "parameter": key, "case": label, "values": vals,
                "printed": printed, "peaks": peaks, "failed": failed,
                "max_peak_change": max(change) if change else math.nan,
                "bottomed_out": sum(bool(r and _ok(r.get(k)) and r[k].metrics.bottomed_out)
                                    for k in KEYS),
                "ranking": _ranking(r), "objective": objective(r, KEYS)})
        out["selected"][reading] = [u.key for u in UNSTATED if moved.get(u.key)]
    return out


def _row_table(rows: Mapping[str, FitResult] | None) -> dict[str, dict[str, Any]]:
    """Per Table 4 row: what the table prints (None where the row failed), lambda_1 as the
    paper prints it (k_p, M_0, or for the synthesised drum its torque at touchdown)."""
    out: dict[str, dict[str, Any]] = {}
    for k in KEYS:
        r = rows.get(k) if rows else None
        if r is None or not _ok(r) or r.params is None:
            out[k] = {"peak_deceleration": None, "eta_E_eff": None, "D": None, "lambda1": None,
                      "bottomed_out": None, "fit_error": None}
            continue
        m, p = r.metrics, r.params
        if p.spring_model == "vrd":
            lam = p.design_foot_force_N * p.leg_length_m * math.cos(p.rest_angle_rad)
        elif p.spring_model == "preloaded-zero-stiffness":
            lam = p.spring_preload_Nm
        else:
            lam = p.spring_rate_Nm_per_rad
        out[k] = {"peak_deceleration": m.peak_deceleration_stroke, "eta_E_eff": m.eta_E_eff,
                  "D": m.D, "lambda1": lam, "bottomed_out": m.bottomed_out,
                  "fit_error": r.error, "E_d": m.E_d, "drop_height_m": p.drop_height_m}
    return out


# ============================================================================= compute ==
def compute(ctx: Context) -> dict[str, Any]:
    """The sensitivity study, the sampled space, the fits under both readings, the held-out fit
    and the search for the largest VRD margin."""
    s = ctx.settings
    t0 = time.perf_counter()
    ev = Evaluator(sim_dt=s.sim_dt, window_s=s.calibration_window_s)
    timings: dict[str, float] = {}
    with ctx.progress.task("calibration: sensitivity study", 1) as adv:
        sens = _sensitivity(ev, adv)
    timings["sensitivity"] = time.perf_counter() - t0
    selected = sens["selected"]
    held_keys = [k for k in KEYS if k not in LEG_KEYS]

    # the space of the damped ranking, sampled by scrambled Sobol points (the damped rows are
    # the same under both readings)
    t1 = time.perf_counter()
    space = [_BY_KEY[k] for k in selected["hinge"]]
    unit = qmc.Sobol(d=len(space), scramble=True, rng=s.seed).random(s.calibration_samples)
    lo, hi = np.array([u.bounds for u in space]).T
    sample_values = [{u.key: u.from_unit(float(c)) for u, c in zip(space, x, strict=True)}
                     for x in qmc.scale(unit, lo, hi)]
    with ctx.progress.task("calibration: sampled space", 1) as adv:
        sample_rows = ev.table4(sample_values, DAMPED_KEYS)
        adv()
    samples = []
    for v, r in zip(sample_values, sample_rows, strict=True):
        damped = r["hinge"] if r else None
        samples.append({
            **v, "ranking": _ranking(damped), "margin": _margin(damped),
            **{f"peak_{k}": (damped[k].metrics.peak_deceleration_stroke
                             if damped and _ok(damped.get(k)) else None) for k in DAMPED_KEYS}})
    timings["sampling"] = time.perf_counter() - t1

    budget = {"popsize": s.calibration_popsize, "maxiter": s.calibration_maxiter,
              "polish": s.calibration_polish, "seed": s.seed}
    fits = {}
    for rd in READINGS:
        with ctx.progress.task(f"calibration: fit, undamped = {rd}",
                               s.calibration_maxiter + 2) as adv:
            fits[rd] = _search(ev, [_BY_KEY[k] for k in selected[rd]],
                               lambda o: objective(o, KEYS), KEYS, rd, advance=adv, **budget)
        timings[f"fit ({rd})"] = fits[rd]["wall_s"]
    best_rd = min(READINGS, key=lambda rd: fits[rd]["score"])
    with ctx.progress.task("calibration: held-out fit", s.calibration_maxiter + 2) as adv:
        held = _search(ev, [_BY_KEY[k] for k in selected[best_rd]],
                       lambda o: objective(o, held_keys), held_keys, best_rd, advance=adv,
                       **budget)
    timings["held-out fit"] = held["wall_s"]
    # the landscape is flat (see the report): where the held-out fit's values score better on
    # all 11 rows, the full fit is polished once more from them
    held_full = objective(ev.table4([held["values"]], KEYS, (best_rd,))[0][best_rd], KEYS)
    fits[best_rd]["held_out_start"] = held_full
    if held_full < fits[best_rd]["score"]:
        t3 = time.perf_counter()
        f = _Objective(ev, [_BY_KEY[k] for k in selected[best_rd]],
                       lambda o: objective(o, KEYS), KEYS, best_rd)
        with ctx.progress.task("calibration: fit polished from the held-out fit", 1) as adv:
            x, fx = f.polish(f.point(held["values"]), s.calibration_polish)
            adv()
        if fx < fits[best_rd]["score"]:
            fits[best_rd].update(values=f.values(x), score=fx, polished_score=fx,
                                 refined_from_held_out=True)
        fits[best_rd]["nfev"] += f.count
        timings[f"fit ({best_rd})"] += time.perf_counter() - t3
    with ctx.progress.task("calibration: largest VRD margin",
                           s.calibration_margin_maxiter + 2) as adv:
        top = max((x for x in samples if math.isfinite(x["margin"])),
                  key=lambda x: x["margin"], default=None)
        margin = _search(ev, [_BY_KEY[k] for k in selected["hinge"]],
                         lambda o: -_nan_to(_margin(o), -1.0), DAMPED_KEYS, "hinge",
                         popsize=s.calibration_popsize, maxiter=s.calibration_margin_maxiter,
                         polish=0, seed=s.seed, advance=adv,
                         starts=[{k: top[k] for k in selected["hinge"]}] if top else [])
    margin["margin"] = -margin["score"]
    timings["margin search"] = margin["wall_s"]

    # the designs reported, refitted beyond the paper's 1e-8
    t2 = time.perf_counter()

    def final_rows(values: Mapping[str, float], rd: str,
                   keys: Sequence[str] = KEYS) -> dict[str, FitResult] | None:
        r = ev.table4([values], keys, (rd,), tol=1e-10)[0]
        return r[rd] if r else None

    final = {
        "default": final_rows({}, "hinge"),
        **{f"fit ({rd})": final_rows(fits[rd]["values"], rd) for rd in READINGS},
        "held-out": final_rows(held["values"], best_rd),
        "largest margin": final_rows(margin["values"], "hinge", DAMPED_KEYS),
    }
    timings["final refits"] = time.perf_counter() - t2
    timings["total"] = time.perf_counter() - t0
    return {
        "sensitivity": sens, "fits": fits, "best_reading": best_rd, "held_out": held,
        "held_keys": held_keys, "space": [u.key for u in space], "samples": samples,
        "margin": margin, "final": final,
        "rows": {name: _row_table(r) for name, r in final.items()},
        "objectives": {name: objective(r, KEYS) for name, r in final.items()
                       if name != "largest margin"},
        "rankings": {name: _ranking(r) for name, r in final.items()},
        "evaluations": ev.evaluations, "timings": timings,
    }


def _nan_to(x: float, v: float) -> float:
    return v if not math.isfinite(x) else x


# ================================================================================ plot ==
def _short(k: str) -> str:
    p = _PAPER[k]
    label = str(p["label"]).replace("Linear ", "lin. ").replace("VRD system (ref.)", "VRD")
    label = label.replace("(k_p = 0)", "k_p = 0").replace("VRD (m_l = ", "VRD m_l=").replace(
        " m_l,ref)", "")
    return label + ("" if p["damped"] else ", undamped")


def plot(ctx: Context, data: dict[str, Any]) -> list[str]:
    """Paper against default against calibrated model per Table 4 row; the sampled space."""
    plt = style.pyplot()
    rows = data["rows"]
    best = f"fit ({data['best_reading']})"
    x = np.arange(len(KEYS))
    quantities = (("peak_deceleration", "peak_deceleration", "ÿ_G,max [m/s²]", 1.0),
                  ("eta_E_eff", "eta_E_eff", "η_E,eff [%]", 100.0), ("D", "lambda2", "D [m]", 1.0))
    fig, axes = plt.subplots(3, 1, figsize=(10.5, 7.6), sharex=True)
    series = (("paper (Table 4)", None, "black"), ("default model", "default", "0.6"),
              (f"calibrated, undamped = {data['best_reading']}", best, "tab:red"))
    for ax, (q, pq, label, scale) in zip(axes, quantities, strict=True):
        for j, (name, key, color) in enumerate(series):
            if key is None:
                vals = [float(_PAPER[k][pq]) * scale for k in KEYS]
            else:
                vals = [np.nan if rows[key][k][q] is None else rows[key][k][q] * scale
                        for k in KEYS]
            ax.bar(x + (j - 1) * 0.27, vals, width=0.27, color=color, label=name)
        held = [rows["held-out"][k][q] for k in LEG_KEYS]
        ax.plot([KEYS.index(k) + 0.27 for k in LEG_KEYS],
                [np.nan if v is None else v * scale for v in held], "x", color="tab:blue",
                ms=8, mew=2, ls="none", label="held-out fit's prediction")
        ax.set_ylabel(label)
        if q == "D":
            lo = min(float(_PAPER[k]["lambda2"]) for k in KEYS)
            ax.set_ylim(0.9 * lo, None)
    axes[0].legend(loc="upper right", ncol=2)
    axes[-1].set_xticks(x, [_short(k) for k in KEYS], rotation=30, ha="right")
    fig.suptitle("Calibration: Table 4 against the default and the calibrated model "
                 "(every row refitted to E_d*, Y_d* by Eqs 35-36)")
    f_rows = ctx.save_fig(fig, "calibration_table4.png")

    space = data["space"]
    xkey = "u" if "u" in space else space[0]
    ckey = "leg_mass_position" if "leg_mass_position" in space else space[-1]
    samples = [s for s in data["samples"] if math.isfinite(s["margin"])]
    fig, ax = plt.subplots(figsize=(6.4, 3.8))
    sc = ax.scatter([s[xkey] for s in samples], [100 * s["margin"] for s in samples],
                    c=[s[ckey] for s in samples], cmap="viridis", s=14)
    fig.colorbar(sc, ax=ax, label=_BY_KEY[ckey].symbol)
    m = data["margin"]
    ax.plot([m["values"][xkey]], [100 * m["margin"]], "*", color="tab:red", ms=14,
            label="largest VRD margin found")
    ax.axhline(0.0, color="k", lw=0.8)
    ax.set_xlabel(f"{_BY_KEY[xkey].symbol}: {_BY_KEY[xkey].meaning} [{_BY_KEY[xkey].unit}]")
    ax.set_ylabel("lowest other damped peak / VRD peak - 1 [%]")
    ax.set_title(f"{len(data['samples'])} Sobol samples of the unstated values: "
                 "above 0 the VRD is the best damped design")
    ax.legend(loc="lower right")
    f_space = ctx.save_fig(fig, "calibration_space.png")
    return [f_rows, f_space]


# ============================================================================ describe ==
def _vals(values: Mapping[str, float], keys: Sequence[str] | None = None) -> str:
    keys = list(values) if keys is None else keys
    return ", ".join(f"{_BY_KEY[k].symbol} = {num(values[k], 3)} {_BY_KEY[k].unit}".rstrip()
                     for k in keys)


def _summary(data: dict[str, Any]) -> dict[str, Any]:
    """The numbers the answer states."""
    samples = data["samples"]
    valid = [s for s in samples if s["ranking"] is not None]
    vrd_best = [s for s in valid if s["ranking"][0] == "vrd-damped"]
    paper_order = [s for s in valid if s["ranking"] == _paper_ranking()]
    ranges = {k: (min(s[k] for s in vrd_best), max(s[k] for s in vrd_best))
              for k in data["space"]} if vrd_best else {}
    halves = {}  # share of VRD-best samples in the lower and upper half of each range
    for k in data["space"]:
        u = _BY_KEY[k]
        mid = u.from_unit(0.5 * (u.bounds[0] + u.bounds[1]))
        low = [s for s in valid if s[k] < mid]
        high = [s for s in valid if s[k] >= mid]
        halves[k] = {"middle": mid,
                     "low": sum(s in vrd_best for s in low) / len(low) if low else math.nan,
                     "high": sum(s in vrd_best for s in high) / len(high) if high else math.nan}
    best = f"fit ({data['best_reading']})"
    fit = data["fits"][data["best_reading"]]
    # the final population of the differential evolution, members within 10 % of its best
    near = [p for p in fit["population"] if p["objective"] <= 1.1 * fit["de_score"]]
    top_ranges = {k: (min(p[k] for p in near), max(p[k] for p in near))
                  for k in fit["fitted"]} if near else {}
    rows = data["rows"]
    leg_err = {k: (rows["held-out"][k]["peak_deceleration"] / float(_PAPER[k]["peak_deceleration"])
                   - 1.0) if rows["held-out"][k]["peak_deceleration"] is not None else math.nan
               for k in LEG_KEYS}
    u_best = data["fits"][data["best_reading"]]["values"].get("u", BASE.u_deg)
    p_u = params_at({"u": u_best})
    m0 = BASE.design_foot_force_N * BASE.leg_length_m * math.cos(p_u.rest_angle_rad)
    return {"n_samples": len(samples), "n_valid": len(valid), "n_vrd_best": len(vrd_best),
            "share_vrd_best": len(vrd_best) / len(valid) if valid else math.nan,
            "n_paper_order": len(paper_order),
            "share_paper_order": len(paper_order) / len(valid) if valid else math.nan,
            "vrd_best_ranges": ranges, "vrd_best_by_half": halves, "best": best,
            "near_best": len(near), "population": len(fit["population"]),
            "near_best_ranges": top_ranges, "leg_prediction_error": leg_err,
            "table2_M0_at_best_u": m0}


def _answer(data: dict[str, Any], sm: dict[str, Any]) -> str:
    """The one-paragraph answer, every number from ``data``."""
    rd = data["best_reading"]
    other = next(r for r in READINGS if r != rd)
    fit, best = data["fits"][rd], sm["best"]
    rows, obj, rk = data["rows"], data["objectives"], data["rankings"]
    damped = "; ".join(f"{_DESIGN[k]} {num(rows[best][k]['peak_deceleration'])} "
                       f"({num(_PAPER[k]['peak_deceleration'])})" for k in DAMPED_KEYS)
    same = rk[best] == _paper_ranking()
    leg = ", ".join(f"{pct(e, 1)}" for e in sm["leg_prediction_error"].values())
    m = data["margin"]
    if sm["n_vrd_best"]:
        reach = (f"the VRD has the lowest damped peak in {sm['n_vrd_best']} of the "
                 f"{sm['n_valid']} that could be fitted ({pct(sm['share_vrd_best'], 1, False)}; "
                 f"the paper's full damped order in {pct(sm['share_paper_order'], 1, False)})")
    else:
        reach = "the VRD has the lowest damped peak in none of them"
    halves = {k: h for k, h in sm["vrd_best_by_half"].items()
              if math.isfinite(h["low"]) and math.isfinite(h["high"])}
    if m["margin"] > 0 and halves:
        k = max(halves, key=lambda q: abs(halves[q]["high"] - halves[q]["low"]))
        h, u = halves[k], _BY_KEY[k]
        upper = h["high"] > h["low"]
        verdict = (
            f"reachable, and it rests on values the paper does not give, above all {u.symbol} "
            f"({u.meaning}): the VRD is best in {pct(h['high'] if upper else h['low'], 0, False)}"
            f" of the samples with {u.symbol} {'above' if upper else 'below'} "
            f"{num(h['middle'], 3)} {u.unit}".rstrip()
            + f" and in {pct(h['low'] if upper else h['high'], 0, False)} of the others")
    elif m["margin"] > 0:
        verdict = "reachable"
    else:
        verdict = "not reachable anywhere the sample and the search looked"
    return (
        f"**Answer.** Within the defensible ranges the model comes closest to Table 4 with "
        f"{_vals(fit['values'])} and Table 4's undamped rows read as switching off "
        f"{READINGS[rd]}: the weighted RMS of the relative residuals over the 11 rows falls from "
        f"{num(obj['default'], 3)} (the defaults) to {num(obj[best], 3)} "
        f"({num(obj[f'fit ({other})'], 3)} with the undamped rows switching off "
        f"{READINGS[other]}). Its damped peaks (paper in brackets, m/s²): {damped}; it ranks "
        f"the damped designs {_names(rk[best])}"
        f"{', the paper' + chr(39) + 's order' if same else ''} (the defaults: "
        f"{_names(rk['default'])}; the paper: {_names(_paper_ranking())}). Fitted without the "
        f"leg-mass rows it predicts their peaks within {leg} of the paper's. Over "
        f"{sm['n_samples']} Sobol samples of {_vals_names(data['space'])}, {reach}; the largest "
        f"VRD margin found is {pct(m['margin'], 1)} (at {_vals(m['values'])}). \"VRD best "
        f"damped\" is therefore {verdict}.")


def _vals_names(keys: Sequence[str]) -> str:
    return ", ".join(_BY_KEY[k].symbol for k in keys)


def describe(ctx: Context, data: dict[str, Any], files: list[str]) -> str:
    s = ctx.settings
    sm = _summary(data)
    rows, fits, rd = data["rows"], data["fits"], data["best_reading"]
    best = sm["best"]
    sens = data["sensitivity"]
    param_rows = []
    for u in UNSTATED:
        fitted = [r for r in READINGS if u.key in sens["selected"][r]]
        param_rows.append([
            f"{u.symbol}: {u.meaning}", f"{num(u.default, 3)} {u.unit}".strip(),
            f"[{num(u.low, 3)}, {num(u.high, 3)}]{' (log)' if u.log else ''}",
            ", ".join(fitted) if fitted else "no (no effect)",
            *[num(fits[r]["values"][u.key], 3) if u.key in fits[r]["values"] else "—"
              for r in READINGS],
            num(data["held_out"]["values"][u.key], 3) if u.key in data["held_out"]["values"]
            else "—", u.reason])
    sens_rows = []
    for c in sens["cases"]:
        if c["reading"] != "hinge":
            continue
        pk = c["peaks"]
        sens_rows.append([c["case"], *[num(pk[k]) for k in DAMPED_KEYS],
                          num(pk["vrd-undamped"]), pct(c["max_peak_change"], 1, False),
                          str(len(c["failed"])), str(c["bottomed_out"]), _names(c["ranking"])])
    other_moved = [c for c in sens["cases"] if c["reading"] == "hinge+ground"
                   and c["parameter"] in ("end_stop_stiffness", "end_stop_damping")]
    table_rows = []
    for k in KEYS:
        p = _PAPER[k]
        d, b = rows["default"][k], rows[best][k]
        table_rows.append([
            _short(k), num(p["peak_deceleration"]), num(d["peak_deceleration"]),
            num(b["peak_deceleration"]),
            pct(b["peak_deceleration"] / float(p["peak_deceleration"]) - 1.0
                if b["peak_deceleration"] is not None else None, 1),
            pct(p["eta_E_eff"], 1, False), pct(d["eta_E_eff"], 1, False),
            pct(b["eta_E_eff"], 1, False), num(p["lambda2"]), num(d["D"]), num(b["D"]),
            f"{p['lambda1_name']} = {num(p['lambda1'], 3)}", num(d["lambda1"], 3),
            num(b["lambda1"], 3), num(b["bottomed_out"])])
    held = data["held_out"]
    held_rows = [[_short(k), num(_PAPER[k]["peak_deceleration"]),
                  num(rows["held-out"][k]["peak_deceleration"]),
                  pct(sm["leg_prediction_error"][k], 1), num(rows[best][k]["peak_deceleration"])]
                 for k in LEG_KEYS]
    rank_rows = [["paper (Table 4)", _names(_paper_ranking()), "—"]] + [
        [name, _names(data["rankings"][name]), num(data["objectives"].get(name), 3)]
        for name in ("default", *(f"fit ({r})" for r in READINGS), "held-out")]
    tm = data["timings"]
    n_fit = {r: len(fits[r]["fitted"]) for r in READINGS}
    return "\n".join([
        "## Calibration: the values the paper does not give, fitted to Table 4",
        "",
        _answer(data, sm),
        "",
        "Every candidate set of values runs the paper's procedure: the VRD reference is refitted "
        "to its design stroke (its H*, hence its E_d*), then every other Table 4 row is fitted "
        "with Eqs 35-36 (λ₁ and the drop height) to Y_d* and that E_d*, all candidates' rows "
        f"in batched kernel calls at the integrator step {s.sim_dt:g} s. The objective is the "
        "weighted RMS of the relative residuals (model - paper) / paper over the rows: the peak "
        "deceleration with weight "
        f"{num(WEIGHTS['peak_deceleration'], 2)}, η_E,eff and D with "
        f"{num(WEIGHTS['eta_E_eff'], 2)} each (the paper's η_E,eff does not follow from its own "
        "peaks as Eq 4 reads, and D follows E_d* more than the unstated values); a candidate "
        "with a row that cannot be fitted scores 10 or more. The fit is scipy's differential "
        f"evolution (seed {s.seed}, population {s.calibration_popsize} × the values fitted, "
        f"{s.calibration_maxiter} generations after the first, the defaults in the first "
        "population), then scipy's Nelder-Mead within the bounds (at most "
        f"{s.calibration_polish} evaluations) from its result (and once more from the "
        "held-out fit's values where those score better on all rows"
        f"{': they did' if fits[rd].get('refined_from_held_out') else ''}), over the values "
        "the sensitivity study finds to move a Table 4 "
        f"peak by more than {pct(SENSITIVITY_THRESHOLD, 0, False)}, for each reading of the "
        f"undamped rows ({n_fit['hinge']} and {n_fit['hinge+ground']} values; "
        f"{fits['hinge']['nfev']} and {fits['hinge+ground']['nfev']} candidate models; "
        "objective after differential evolution "
        f"{num(fits['hinge']['de_score'], 3)} and {num(fits['hinge+ground']['de_score'], 3)}, "
        f"at the end {num(fits['hinge']['score'], 3)} and "
        f"{num(fits['hinge+ground']['score'], 3)}). λ₁ is not fitted to the paper's: it is a "
        "check.",
        "",
        "### The values the paper does not give",
        "",
        md_table(["value", "default", "range", "fitted (reading)", "fit (hinge)",
                  "fit (hinge+ground)", "held-out fit", "why this range"], param_rows),
        "",
        "Ground contact: Table 2 gives k_gd, c_gd and μ_gd; the contact law's form (the ground "
        "pushes, never pulls, and damps only in contact) and the point foot are fixed by the "
        "physics, not numbers to fit. The printed c and c_gd (misprinted units) stay at their "
        "printed numbers; the sensitivity study shows what they do.",
        "",
        "### Sensitivity: one value at a time, Table 4 refitted",
        "",
        "The damped rows' peaks, the undamped VRD's, the largest change of any of the 11 peaks "
        "from the defaults, the rows that could not be fitted, those that bottom out, and the "
        "damped ranking (undamped rows switching off the hinge damper alone):",
        "",
        md_table(["case", *[f"{_DESIGN[k]} [m/s²]" for k in DAMPED_KEYS], "VRD undamped",
                  "largest change", "rows not fitted", "bottomed out", "damped ranking"],
                 sens_rows),
        "",
        f"v_μ,tol has no effect (μ_gd = 0 in Table 2), and the end stop none while no row "
        f"bottoms out. With the undamped rows switching off the ground's damping too, the "
        f"undamped legs bottom out and the end stop moves their peaks (largest change "
        f"{pct(max(c['max_peak_change'] for c in other_moved), 0, False)}), so that reading "
        f"fits k_end and c_end as well.",
        "",
        "### The calibrated model per row",
        "",
        f"Calibrated: the better of the two fits (undamped = {rd}). λ₁ as Table 4 prints it "
        "(the synthesised drum's M_0 is its torque at touchdown).",
        "",
        md_table(["row", "ÿ paper", "default", "calibrated", "residual", "η paper", "default",
                  "calibrated", "D paper", "default", "calibrated", "λ₁ paper", "default",
                  "calibrated", "bottomed out"], table_rows),
        "",
        f"![calibration per row]({files[0]})",
        "",
        f"At the calibrated u Table 2's drum has the torque {num(sm['table2_M0_at_best_u'], 4)} "
        f"N m at touchdown (Table 2 prints M_0 = "
        f"{num(PV.TABLE2_CHARACTERISTICS['M_0'][0], 5)} N m; the default u = 0 gives "
        f"{num(BASE.design_foot_force_N * BASE.leg_length_m * math.cos(BASE.rest_angle_rad), 4)}"
        " N m).",
        "",
        "### The damped ranking",
        "",
        md_table(["model", "damped designs, lowest peak first", "objective"], rank_rows),
        "",
        "### Held-out check: fitted without the leg-mass rows",
        "",
        f"Fitted to the {len(data['held_keys'])} other rows (undamped = {rd}; objective over "
        f"them {num(held['score'], 3)}): {_vals(held['values'])}. Its predictions of the "
        "leg-mass rows:",
        "",
        md_table(["row", "paper [m/s²]", "held-out prediction", "residual", "full fit"],
                 held_rows),
        "",
        "### The rankings the space allows",
        "",
        "Where the VRD is the best damped design, the samples span "
        + ("; ".join(f"{_BY_KEY[k].symbol} {num(lo, 3)} to {num(hi, 3)}"
                     for k, (lo, hi) in sm["vrd_best_ranges"].items()) or "nothing")
        + ".",
        "",
        f"A scrambled Sobol sample (seed {s.seed}) of {sm['n_samples']} points over "
        f"{_vals_names(data['space'])} (their ranges above; the others at their defaults): "
        f"{sm['n_valid']} could be fitted; the VRD is the best damped design in "
        f"{sm['n_vrd_best']} ({pct(sm['share_vrd_best'], 1, False)}), the paper's damped order "
        f"holds in {sm['n_paper_order']} ({pct(sm['share_paper_order'], 1, False)}). "
        "A differential-evolution search for the largest VRD margin (lowest other damped peak "
        f"over the VRD's, minus 1) finds {pct(data['margin']['margin'], 1)} at "
        f"{_vals(data['margin']['values'])}.",
        "",
        "The share of the fitted samples in which the VRD is the best damped design, in the "
        "lower and the upper half of each value's range:",
        "",
        md_table(["value", "halves split at", "lower half", "upper half"],
                 [[f"{_BY_KEY[k].symbol}: {_BY_KEY[k].meaning}",
                   f"{num(h['middle'], 3)} {_BY_KEY[k].unit}".rstrip(),
                   pct(h["low"], 1, False), pct(h["high"], 1, False)]
                  for k, h in sm["vrd_best_by_half"].items()]),
        "",
        f"![the sampled space]({files[1]})",
        "",
        f"How well Table 4 determines the values: of the final population of the fit "
        f"(undamped = {rd}), {sm['near_best']} of {sm['population']} members lie within 10 % "
        f"of its best objective ({num(fits[rd]['de_score'], 3)} before the polish); they span "
        + "; ".join(f"{_BY_KEY[k].symbol} {num(lo, 3)} to {num(hi, 3)}"
                    for k, (lo, hi) in sm["near_best_ranges"].items())
        + f". The held-out fit, on 8 of the 11 rows, ends at {_vals(held['values'])}.",
        "",
        f"Wall time of this section: {num(tm['total'], 3)} s (sensitivity "
        f"{num(tm['sensitivity'], 3)} s, fits {num(tm['fit (hinge)'], 3)} and "
        f"{num(tm['fit (hinge+ground)'], 3)} s, held-out fit {num(tm['held-out fit'], 3)} s, "
        f"sampling {num(tm['sampling'], 3)} s, margin search {num(tm['margin search'], 3)} s); "
        f"{data['evaluations']} candidate models, each a full Table 4 (11 rows) or its 4 damped "
        "rows.",
        "",
    ])


# ============================================================================= section ==
def section(ctx: Context) -> None:
    data = compute(ctx)
    files = plot(ctx, data)
    text = describe(ctx, data, files)
    sm = _summary(data)
    ctx.save_csv("calibration_rows.csv", [
        {"key": k, "label": _PAPER[k]["label"], "damped": _PAPER[k]["damped"],
         **{f"paper_{q}": _PAPER[k][pq] for q, pq in (("peak_deceleration", "peak_deceleration"),
                                                      ("eta_E_eff", "eta_E_eff"),
                                                      ("D", "lambda2"), ("lambda1", "lambda1"))},
         **{f"{name}_{q}": data["rows"][name][k][q]
            for name in ("default", *(f"fit ({r})" for r in READINGS), "held-out")
            for q in ("peak_deceleration", "eta_E_eff", "D", "lambda1", "bottomed_out")}}
        for k in KEYS])
    ctx.save_csv("calibration_sensitivity.csv", [
        {"reading": c["reading"], "parameter": c["parameter"], "case": c["case"],
         **{f"peak_{k}": v for k, v in c["peaks"].items()},
         "max_peak_change": c["max_peak_change"], "rows_not_fitted": len(c["failed"]),
         "bottomed_out": c["bottomed_out"], "ranking": _names(c["ranking"]),
         "objective": c["objective"]} for c in data["sensitivity"]["cases"]])
    ctx.save_csv("calibration_samples.csv", [
        {**{k: v for k, v in smp.items() if k != "ranking"}, "ranking": _names(smp["ranking"])}
        for smp in data["samples"]])
    ctx.data["calibration"] = {
        "files": files,
        "unstated": [{"key": u.key, "symbol": u.symbol, "meaning": u.meaning, "unit": u.unit,
                      "low": u.low, "high": u.high, "default": u.default, "log": u.log,
                      "reason": u.reason}
                     for u in UNSTATED],
        "weights": WEIGHTS, "sensitivity_threshold": SENSITIVITY_THRESHOLD,
        "selected": data["sensitivity"]["selected"],
        "fits": {r: {k: v for k, v in f.items()} for r, f in data["fits"].items()},
        "best_reading": data["best_reading"], "held_out": data["held_out"],
        "objectives": data["objectives"],
        "rankings": {k: v for k, v in data["rankings"].items()},
        "paper_ranking": _paper_ranking(),
        "rows": {name: {k: {q: v for q, v in r.items()} for k, r in t.items()}
                 for name, t in data["rows"].items()},
        "samples": {"n": sm["n_samples"], "fitted": sm["n_valid"], "vrd_best": sm["n_vrd_best"],
                    "share_vrd_best": sm["share_vrd_best"],
                    "paper_order": sm["n_paper_order"],
                    "share_paper_order": sm["share_paper_order"],
                    "vrd_best_ranges": sm["vrd_best_ranges"], "space": data["space"]},
        "margin": data["margin"], "leg_prediction_error": sm["leg_prediction_error"],
        "table2_M0_at_best_u": sm["table2_M0_at_best_u"],
        "evaluations": data["evaluations"], "timings_s": data["timings"],
        "answer": _answer(data, sm),
    }
    ctx.report["calibration"] = text
