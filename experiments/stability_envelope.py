"""The landing-stability envelope of the passive designs on the planar (3 d.o.f.) model.

    python -m experiments.stability_envelope [--out results/envelope] [--json] [--quick]
        [--grid 17] [--designs NAMES] [--drop-height 0.3] [--friction 0.3] [--soil paper]
        [--duration 1.5] [--samples 1] [--seed 0] [--no-cache]

For each passive design (the spring models of Sec 3.3 with Table 2's hinge damping, and the VRD
with its ratchets engaged from touchdown) it lands the three-legged lander on a grid of touchdown
conditions, slope x horizontal velocity and slope x pitch, all in one batched kernel run, and
marks where the landing ends without tip-over, crash or bottom-out (``PlanarMetrics.landed``).
It writes the outcomes of every landing (``envelope_landings.csv``), the boundary as data (for
each design, chart and slope, the interval of the other condition around the nominal touchdown
within which every landing succeeded: ``envelope_boundary.csv`` and ``envelope.json``) and a
figure (``envelope.png``). Results are cached under ``--out``/cache keyed by every setting, so a
second run only draws. ``--samples N`` lands N touchdowns per cell drawn uniformly within it
(seeded by ``--seed``) instead of the cell centre, and marks the cell safe when all succeed.

The core is :func:`envelope`, which takes the designs, the grid and a *policy*: a callable that
sees the batch every control step and returns the controls of every lander (hinge damping of
leg 1 and legs 2-3, their ratchets). The passive designs use :func:`passive_policy`; a controller
of the planar environment can be passed the same way.

The default touchdown speed is that of a 0.3 m drop (2.43 m/s): from Table 2's 0.5 m every passive
design already bottoms out on flat ground (docs/model.md §8), so its envelope would be empty.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import math
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from vrd_gym.jsonsafe import json_safe
from vrd_gym.params import SPRING_MODELS
from vrd_gym.params_planar import PlanarLanderParams
from vrd_gym.physics.planar_metrics import METRIC
from vrd_gym.simulation_planar import DEFAULT_PLANAR_SIM_DT, PlanarLanderBatch

__all__ = [
    "CHARTS",
    "Design",
    "EnvelopeResult",
    "Grid",
    "Policy",
    "boundary",
    "envelope",
    "main",
    "passive_designs",
    "passive_policy",
]

#: A policy: called every control step with the batch and the time since touchdown [s],
#: returns (damping (N, 2) [N m s/rad], ratchet (N, 2) bool) for leg 1 and legs 2-3.
Policy = Callable[[PlanarLanderBatch, float], tuple[np.ndarray, np.ndarray]]

#: The two charts: the condition varied against the slope, and its field.
CHARTS: dict[str, str] = {
    "horizontal_velocity": "touchdown_horizontal_velocity_m_s",
    "pitch": "touchdown_pitch_deg",
}
CACHE_VERSION = 1


@dataclass(frozen=True)
class Design:
    """A passive design: leg parameters and its constant controls."""

    name: str
    leg: dict = field(default_factory=dict)  # LanderParams fields
    ratchet: bool = False  # the ratchets engaged from touchdown on

    def params(self, base: PlanarLanderParams) -> PlanarLanderParams:
        return base.with_leg(**self.leg) if self.leg else base


def passive_designs() -> list[Design]:
    """The spring models of Sec 3.3 with Table 2's hinge damping, and the VRD with ratchets."""
    designs = [Design(f"passive-{model}", {"spring_model": model}) for model in SPRING_MODELS]
    designs.append(Design("passive-vrd-ratchet", {"spring_model": "vrd"}, ratchet=True))
    return designs


def passive_policy(batch: PlanarLanderBatch, ratchet: np.ndarray) -> Policy:
    """The constant controls of passive landers: each lander's own hinge damping (Table 2's, or
    0 undamped) on all legs, and its ratchets as given ((N,) bool, engaged from touchdown)."""
    damping = np.array([[p.leg.effective_hinge_damping] * 2 for p in batch.params])
    held = np.repeat(np.asarray(ratchet, dtype=bool)[:, None], 2, axis=1)

    def policy(_batch: PlanarLanderBatch, _t: float) -> tuple[np.ndarray, np.ndarray]:
        return damping, held

    return policy


@dataclass(frozen=True)
class Grid:
    """The touchdown conditions: slopes [deg] against horizontal velocities [m/s] and pitches
    [deg] (cell centres); the other conditions come from ``base``."""

    slopes_deg: tuple[float, ...]
    horizontal_velocities_m_s: tuple[float, ...]
    pitches_deg: tuple[float, ...]

    @staticmethod
    def regular(n_slope=17, n_velocity=17, n_pitch=17, max_slope=20.0, max_velocity=1.0,
                max_pitch=10.0) -> Grid:
        return Grid(tuple(np.linspace(-max_slope, max_slope, n_slope).round(6)),
                    tuple(np.linspace(-max_velocity, max_velocity, n_velocity).round(6)),
                    tuple(np.linspace(-max_pitch, max_pitch, n_pitch).round(6)))

    def axis(self, chart: str) -> tuple[float, ...]:
        if chart == "horizontal_velocity":
            return self.horizontal_velocities_m_s
        return self.pitches_deg

    def spacing(self, values: Sequence[float]) -> float:
        return float(values[1] - values[0]) if len(values) > 1 else 0.0


@dataclass
class EnvelopeResult:
    """Every landing of an envelope run: its design, chart, cell and outcome."""

    rows: list[dict]
    settings: dict
    wall_s: float = 0.0

    def safe(self, design: str, chart: str, grid: Grid) -> np.ndarray:
        """(n_slope, n_other) bool: the cells where every landing succeeded."""
        axis = grid.axis(chart)
        out = np.ones((len(grid.slopes_deg), len(axis)), dtype=bool)
        for r in self.rows:
            if r["design"] == design and r["chart"] == chart:
                out[r["i_slope"], r["i_other"]] &= bool(r["landed"])
        return out


def envelope(
    designs: Sequence[Design],
    grid: Grid,
    base: PlanarLanderParams,
    *,
    policy: Callable[[PlanarLanderBatch, np.ndarray], Policy] = passive_policy,
    duration_s: float = 1.5,
    sim_dt: float = DEFAULT_PLANAR_SIM_DT,
    ctrl_dt: float = 1e-3,
    samples: int = 1,
    seed: int = 0,
) -> EnvelopeResult:
    """Land every design on every cell of both charts in one batch and return the outcomes.

    ``policy(batch, ratchet)`` builds the callable that gives the controls every ``ctrl_dt``
    (``ratchet`` the designs' ratchet flags per lander); the default is :func:`passive_policy`.
    ``samples`` > 1 draws that many touchdowns uniformly within each cell (seeded).
    """
    if not (math.isfinite(duration_s) and duration_s > 0):
        raise ValueError(f"duration_s = {duration_s!r} is outside its valid range (0, inf) s")
    n_sub = int(round(ctrl_dt / sim_dt))
    if n_sub < 1 or abs(n_sub * sim_dt - ctrl_dt) > 1e-12:
        raise ValueError(f"ctrl_dt = {ctrl_dt!r} must hold a whole number of sim_dt = {sim_dt!r}")
    if samples < 1:
        raise ValueError(f"samples = {samples!r} is outside its valid range [1, inf)")
    rng = np.random.default_rng(seed)
    t0 = time.perf_counter()
    landers, labels = [], []
    ds = grid.spacing(grid.slopes_deg)
    for design in designs:
        params0 = design.params(base)
        for chart, name in CHARTS.items():
            axis = grid.axis(chart)
            dx = grid.spacing(axis)
            for i, slope in enumerate(grid.slopes_deg):
                for k, value in enumerate(axis):
                    for _ in range(samples):
                        a, v = slope, value
                        if samples > 1:
                            a = slope + ds * (rng.random() - 0.5)
                            v = value + dx * (rng.random() - 0.5)
                        try:
                            p = params0.replace(slope_deg=float(a), **{name: float(v)})
                            landers.append(p)
                        except ValueError:
                            continue  # outside the model's range: reported as not landed
                        labels.append((design, chart, i, k, float(a), float(v)))
    batch = PlanarLanderBatch(landers, sim_dt)
    ratchet = np.array([lab[0].ratchet for lab in labels])
    act = policy(batch, ratchet)
    steps = int(round(duration_s / ctrl_dt))
    for step in range(steps):
        damping, held = act(batch, step * ctrl_dt)
        batch.step(damping, held, n_sub)
    batch.check_finite()
    metrics = batch.metrics_array()
    rows = []
    for (design, chart, i, k, a, v), m in zip(labels, metrics, strict=True):
        rows.append({
            "design": design.name, "chart": chart, "i_slope": i, "i_other": k,
            "slope_deg": a, chart: v,
            "landed": bool(m[METRIC.LANDED]), "tipped_over": bool(m[METRIC.TIPPED_OVER]),
            "crashed": bool(m[METRIC.CRASHED]), "bottomed_out": bool(m[METRIC.BOTTOMED_OUT]),
            "peak_deceleration": float(m[METRIC.PEAK_DECELERATION]),
            "max_pitch_deg": math.degrees(m[METRIC.MAX_PITCH]),
            "min_stability_margin_m": float(m[METRIC.MIN_STABILITY_MARGIN]),
            "slide_distance_m": float(m[METRIC.SLIDE_DISTANCE]),
        })
    settings = {"duration_s": duration_s, "sim_dt": sim_dt, "ctrl_dt": ctrl_dt,
                "samples": samples, "seed": seed, "grid": asdict(grid),
                "designs": [asdict(d) for d in designs], "landings": len(landers)}
    return EnvelopeResult(rows, settings, time.perf_counter() - t0)


def boundary(result: EnvelopeResult, grid: Grid) -> list[dict]:
    """For each design, chart and slope: the interval of the other condition around the nominal
    (the cell nearest 0) within which every landing succeeded (None where that one failed)."""
    out = []
    designs = list(dict.fromkeys(r["design"] for r in result.rows))
    for design in designs:
        for chart in CHARTS:
            axis = np.array(grid.axis(chart))
            safe = result.safe(design, chart, grid)
            centre = int(np.argmin(np.abs(axis)))
            for i, slope in enumerate(grid.slopes_deg):
                row = safe[i]
                lo = hi = None
                if row[centre]:
                    a = centre
                    while a > 0 and row[a - 1]:
                        a -= 1
                    b = centre
                    while b < len(row) - 1 and row[b + 1]:
                        b += 1
                    lo, hi = float(axis[a]), float(axis[b])
                out.append({"design": design, "chart": chart, "slope_deg": float(slope),
                            "low": lo, "high": hi, "safe_cells": int(row.sum()),
                            "cells": int(row.size)})
    return out


def _plot(result: EnvelopeResult, grid: Grid, path: Path) -> None:
    import matplotlib  # noqa: PLC0415 (optional, only for the figure)

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # noqa: PLC0415

    designs = list(dict.fromkeys(r["design"] for r in result.rows))
    fig, axes = plt.subplots(2, len(designs), figsize=(2.6 * len(designs), 5.6), squeeze=False,
                             sharey="row")
    units = {"horizontal_velocity": "horizontal velocity [m/s]", "pitch": "pitch [deg]"}
    slopes = np.array(grid.slopes_deg)
    for col, design in enumerate(designs):
        for row, chart in enumerate(CHARTS):
            ax = axes[row, col]
            axis = np.array(grid.axis(chart))
            safe = result.safe(design, chart, grid)
            ax.pcolormesh(slopes, axis, safe.T.astype(float), cmap="RdYlGn", vmin=0, vmax=1,
                          shading="nearest")
            bnd = [b for b in boundary(result, grid) if b["design"] == design
                   and b["chart"] == chart]
            lows = [b["low"] if b["low"] is not None else np.nan for b in bnd]
            highs = [b["high"] if b["high"] is not None else np.nan for b in bnd]
            ax.plot(slopes, lows, "k-", lw=1.0)
            ax.plot(slopes, highs, "k-", lw=1.0)
            ax.set_xlabel("slope [deg]", fontsize=8)
            if col == 0:
                ax.set_ylabel(units[chart], fontsize=8)
            if row == 0:
                ax.set_title(design.replace("passive-", ""), fontsize=8)
            ax.tick_params(labelsize=7)
    s = result.settings
    fig.suptitle(f"landing-stability envelope (green: no tip-over, crash or bottom-out; lines: "
                 f"the boundary around the nominal touchdown), {s['duration_s']:g} s after "
                 f"touchdown", fontsize=9)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _cache_key(settings: dict, base: PlanarLanderParams) -> str:
    blob = json.dumps({"v": CACHE_VERSION, "settings": settings, "base": base.to_dict()},
                      sort_keys=True, default=str)
    return hashlib.sha256(blob.encode()).hexdigest()[:16]


def run(designs: Sequence[Design], grid: Grid, base: PlanarLanderParams, out: Path,
        use_cache: bool = True, **kwargs) -> EnvelopeResult:
    """:func:`envelope`, cached in ``out/cache`` under a hash of every setting."""
    settings = {"grid": asdict(grid), "designs": [asdict(d) for d in designs], **kwargs}
    cache = out / "cache" / f"envelope-{_cache_key(settings, base)}.json"
    if use_cache and cache.exists():
        payload = json.loads(cache.read_text())
        return EnvelopeResult(payload["rows"], payload["settings"], payload["wall_s"])
    result = envelope(designs, grid, base, **kwargs)
    cache.parent.mkdir(parents=True, exist_ok=True)
    tmp = cache.with_suffix(".tmp")
    tmp.write_text(json.dumps(json_safe({"rows": result.rows, "settings": result.settings,
                                         "wall_s": result.wall_s}), allow_nan=False))
    tmp.replace(cache)  # never a half-written cache file
    return result


def _write_csv(rows: list[dict], path: Path) -> None:
    import csv  # noqa: PLC0415

    keys = list(dict.fromkeys(k for r in rows for k in r))
    tmp = path.with_suffix(".tmp")
    with open(tmp, "w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=keys)
        writer.writeheader()
        writer.writerows(rows)
    tmp.replace(path)


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m experiments.stability_envelope",
                                     description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("results/envelope"))
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument("--quick", action="store_true", help="a 5x5 grid, two designs")
    parser.add_argument("--grid", type=int, default=17,
                        help="cells per axis of each chart (default 17)")
    parser.add_argument("--designs", default=None,
                        help="comma-separated design names (default: every passive design)")
    parser.add_argument("--drop-height", type=float, default=0.3,
                        help="drop height setting the vertical touchdown speed [m] (default 0.3)")
    parser.add_argument("--friction", type=float, default=0.3, help="mu of the ground")
    parser.add_argument("--soil", choices=("paper", "plastic"), default="paper")
    parser.add_argument("--duration", type=float, default=1.5,
                        help="time after touchdown [s] (default 1.5)")
    parser.add_argument("--samples", type=int, default=1, help="touchdowns per cell")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--no-cache", action="store_true")
    args = parser.parse_args(argv)
    try:
        base = PlanarLanderParams(soil_model=args.soil).with_leg(
            drop_height_m=args.drop_height, ground_friction=args.friction)
        if args.grid < 2:
            raise ValueError(f"--grid {args.grid!r} is outside its valid range [2, inf)")
        n = 5 if args.quick else args.grid
        grid = Grid.regular(n, n, n)
        designs = passive_designs()
        names = ("passive-vrd,passive-vrd-ratchet" if args.quick and args.designs is None
                 else args.designs)
        if names is not None:
            known = {d.name: d for d in designs}
            unknown = [x for x in names.split(",") if x not in known]
            if unknown:
                raise ValueError(f"--designs {','.join(unknown)} unknown; valid: "
                                 f"{', '.join(known)}")
            designs = [known[x] for x in names.split(",")]
        result = run(designs, grid, base, args.out, use_cache=not args.no_cache,
                     duration_s=args.duration, samples=args.samples, seed=args.seed)
    except ValueError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    bnd = boundary(result, grid)
    args.out.mkdir(parents=True, exist_ok=True)
    _write_csv(result.rows, args.out / "envelope_landings.csv")
    _write_csv(bnd, args.out / "envelope_boundary.csv")
    summary = {}
    for design in dict.fromkeys(r["design"] for r in result.rows):
        summary[design] = {chart: float(np.mean([r["landed"] for r in result.rows
                                                 if r["design"] == design
                                                 and r["chart"] == chart]))
                           for chart in CHARTS}
    payload = json_safe({"settings": result.settings, "base": base.to_dict(),
                         "safe_fraction": summary, "boundary": bnd,
                         "wall_s": result.wall_s, "figure": str(args.out / "envelope.png")})
    (args.out / "envelope.json").write_text(json.dumps(payload, indent=1, allow_nan=False))
    try:
        _plot(result, grid, args.out / "envelope.png")
    except ImportError:
        payload["figure"] = None
    if args.json:
        print(json.dumps(payload, allow_nan=False))
        return 0
    print(f"{result.settings['landings']} landings of {args.duration:g} s in "
          f"{result.wall_s:.1f} s (0 s: cached); drop {args.drop_height:g} m, mu "
          f"{args.friction:g}, {args.soil} soil")
    for design, fractions in summary.items():
        print(f"  {design:28s} safe: "
              f"slope x velocity {100 * fractions['horizontal_velocity']:5.1f} %,"
              f" slope x pitch {100 * fractions['pitch']:5.1f} %")
    print(f"written: {args.out / 'envelope.png'}, envelope_boundary.csv, envelope_landings.csv, "
          "envelope.json")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
