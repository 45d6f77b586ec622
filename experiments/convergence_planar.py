"""Step-size study of the planar kernel: the basis of its default ``sim_dt``.

    python -m experiments.convergence_planar [--duration 0.25] [--out DIR] [--json] [--quick]

For every spring model and a set of touchdowns (flat and level; slopes of +-10 deg with
horizontal velocity, pitch, pitch rate and friction) it lands the planar lander at halving steps
and against the tight-tolerance scipy reference of the same model, and prints for each step the
change of the peak deceleration, of Y_d and of the largest pitch against the next (halved) step,
their error against the reference, the largest trajectory difference from the reference
(positions over their range, angles over the largest angle range) and the energy-balance error
relative to the initial energy. The default step (``simulation_planar.DEFAULT_PLANAR_SIM_DT``) is
the largest at which every landing's peak deceleration lies within 0.2 % of the reference and every
halving changes the peak deceleration and Y_d by less than 0.2 %.
"""

from __future__ import annotations

import argparse
import csv
import json
from pathlib import Path

import numpy as np

from vrd_gym.jsonsafe import json_safe
from vrd_gym.params import SPRING_MODELS
from vrd_gym.params_planar import PlanarLanderParams
from vrd_gym.physics.planar_reference import reference_landing
from vrd_gym.simulation_planar import DEFAULT_PLANAR_SIM_DT, simulate_planar_landing

STEPS = (8e-5, 4e-5, 2e-5, 1e-5, 5e-6)  # each 1 ms / n (a control step holds whole substeps)
REFERENCE_SAMPLE_S = 5e-6  # every step of the list lands on this grid

#: Touchdowns of the study: (label, planar fields, leg fields).
TOUCHDOWNS = (
    ("flat", {}, {}),
    ("slope+10 vx+0.5 pitch+3 mu0.3", dict(slope_deg=10.0, touchdown_horizontal_velocity_m_s=0.5,
                                           touchdown_pitch_deg=3.0,
                                           touchdown_pitch_rate_deg_s=10.0),
     dict(ground_friction=0.3)),
    ("slope-10 vx-0.5 pitch-3 mu0.3", dict(slope_deg=-10.0, touchdown_horizontal_velocity_m_s=-0.5,
                                           touchdown_pitch_deg=-3.0,
                                           touchdown_pitch_rate_deg_s=10.0),
     dict(ground_friction=0.3)),
    ("slope-5 vx+0.3 mu0", dict(slope_deg=-5.0, touchdown_horizontal_velocity_m_s=0.3), {}),
)


def _traj_diff(run, ref) -> tuple[float, float]:
    idx = np.round(run.time / REFERENCE_SAMPLE_S).astype(int)
    ok = idx < ref.time.size
    s, r = run.states[ok], ref.states[idx[ok]]
    pos = max(np.ptp(r[:, 0]), np.ptp(r[:, 1]))
    ang = max(np.ptp(r[:, 2]), np.ptp(r[:, 3]), np.ptp(r[:, 4]))
    return (max(np.abs(s[:, c] - r[:, c]).max() for c in (0, 1)) / pos,
            max(np.abs(s[:, c] - r[:, c]).max() for c in (2, 3, 4)) / ang)


def study(duration_s: float = 0.25, steps=STEPS, springs=SPRING_MODELS,
          touchdowns=TOUCHDOWNS, drop_height_m: float = 0.3) -> list[dict]:
    rows = []
    for spring in springs:
        for label, planar, leg in touchdowns:
            params = PlanarLanderParams(**planar).with_leg(spring_model=spring,
                                                           drop_height_m=drop_height_m, **leg)
            ref = reference_landing(params, duration_s=duration_s, sample_dt=REFERENCE_SAMPLE_S)
            runs = [simulate_planar_landing(params, sim_dt=dt, duration_s=duration_s,
                                            record_every=1) for dt in steps]
            for k, (dt, run) in enumerate(zip(steps, runs, strict=True)):
                m = run.metrics
                half = runs[k + 1].metrics if k + 1 < len(runs) else None
                pos, ang = _traj_diff(run, ref)

                def change(name, m=m, half=half):
                    return None if half is None else abs(getattr(m, name) / getattr(half, name) - 1)

                rows.append({
                    "spring": spring,
                    "touchdown": label,
                    "sim_dt": dt,
                    "peak_deceleration": m.peak_deceleration,
                    "Y_d": m.Y_d,
                    "max_pitch": m.max_pitch,
                    "peak_change_on_halving": change("peak_deceleration"),
                    "Y_d_change_on_halving": change("Y_d"),
                    "max_pitch_change_on_halving": change("max_pitch") if m.max_pitch > 1e-6
                    else None,
                    "peak_error_vs_reference": abs(m.peak_deceleration
                                                   / ref.metrics.peak_deceleration - 1),
                    "Y_d_error_vs_reference": abs(m.Y_d / ref.metrics.Y_d - 1),
                    "position_error_vs_reference": pos,
                    "angle_error_vs_reference": ang,
                    "energy_error_relative": m.energy_balance_error / m.energy_initial,
                })
    return rows


def largest_converged_step(rows: list[dict], bound: float = 2e-3) -> float | None:
    """The largest step at which every case's peak deceleration is within ``bound`` of the
    reference and its halving changes peak and Y_d by less than ``bound``."""
    good = None
    for dt in sorted({r["sim_dt"] for r in rows}):
        at = [r for r in rows if r["sim_dt"] == dt and r["peak_change_on_halving"] is not None]
        if at and all(r["peak_change_on_halving"] < bound and r["Y_d_change_on_halving"] < bound
                      and r["peak_error_vs_reference"] < bound for r in at):
            good = dt
        elif at:
            break
    return good


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=0.25,
                        help="time after touchdown [s] (the landing phase; default 0.25)")
    parser.add_argument("--out", type=Path, default=None, help="write convergence_planar.csv here")
    parser.add_argument("--json", action="store_true")
    parser.add_argument("--quick", action="store_true", help="one spring, two touchdowns")
    args = parser.parse_args(argv)
    if not (np.isfinite(args.duration) and args.duration > 0):
        parser.error(f"--duration must be positive; got {args.duration!r}")
    springs = ("vrd",) if args.quick else SPRING_MODELS
    touchdowns = TOUCHDOWNS[:2] if args.quick else TOUCHDOWNS
    steps = STEPS[1:4] if args.quick else STEPS
    rows = study(args.duration, steps=steps, springs=springs, touchdowns=touchdowns)
    converged = largest_converged_step(rows)
    if args.out:
        args.out.mkdir(parents=True, exist_ok=True)
        with open(args.out / "convergence_planar.csv", "w", newline="") as fh:
            writer = csv.DictWriter(fh, fieldnames=list(rows[0]))
            writer.writeheader()
            writer.writerows(rows)
    if args.json:
        print(json.dumps(json_safe({"rows": rows, "default_sim_dt": DEFAULT_PLANAR_SIM_DT,
                                    "largest_converged_step": converged}), allow_nan=False))
        return 0
    from rich.console import Console  # noqa: PLC0415
    from rich.table import Table  # noqa: PLC0415

    table = Table(title=f"planar convergence, {args.duration:g} s after touchdown (default "
                        f"sim_dt {DEFAULT_PLANAR_SIM_DT:g} s)")
    for col in ("spring", "touchdown", "sim_dt [s]", "d peak on halving", "d Y_d on halving",
                "peak err vs ref", "Y_d err vs ref", "pos err", "angle err", "energy err / E0"):
        table.add_column(col, justify="right")

    def pct(x):
        return "" if x is None else f"{100 * x:.3f} %"

    for r in rows:
        table.add_row(r["spring"], r["touchdown"], f"{r['sim_dt']:.3g}",
                      pct(r["peak_change_on_halving"]), pct(r["Y_d_change_on_halving"]),
                      pct(r["peak_error_vs_reference"]), pct(r["Y_d_error_vs_reference"]),
                      f"{r['position_error_vs_reference']:.1e}",
                      f"{r['angle_error_vs_reference']:.1e}",
                      f"{r['energy_error_relative']:.1e}",
                      style="bold" if r["sim_dt"] == DEFAULT_PLANAR_SIM_DT else None)
    Console(width=190).print(table)
    print(f"largest step within 0.2 % of the reference and of its halving everywhere: {converged}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
