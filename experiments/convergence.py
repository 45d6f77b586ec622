"""Convergence study of the fixed-step integrator: the basis of the default ``sim_dt``.

    python -m experiments.convergence [--drop-height 0.5] [--out DIR] [--json]

For every spring model, damped and undamped, it runs the drop at a sequence of halving steps and
the tight-tolerance scipy reference of the same model, and prints for each step the change of
the peak deceleration and of Y_d against the next (halved) step, their error against the
reference, and the energy-balance error relative to the initial energy. The default step is the
largest for which every halving changes the peak and Y_d by less than 0.2 %.
"""

from __future__ import annotations

import argparse
import csv
import json
from pathlib import Path

from vrd_gym.params import SPRING_MODELS, LanderParams
from vrd_gym.physics.reference import reference_drop
from vrd_gym.simulation import DEFAULT_SIM_DT, simulate_drop

STEPS = (4e-4, 2e-4, 1e-4, 5e-5, 2.5e-5, 1.25e-5)


def study(drop_height_m: float = 0.5, steps=STEPS) -> list[dict]:
    rows = []
    for spring in SPRING_MODELS:
        for damped in (True, False):
            params = LanderParams(spring_model=spring, damped=damped, drop_height_m=drop_height_m)
            ref = reference_drop(params).metrics
            runs = [simulate_drop(params, sim_dt=dt, record_every=None).metrics for dt in steps]
            for k, (dt, m) in enumerate(zip(steps, runs, strict=True)):
                half = runs[k + 1] if k + 1 < len(runs) else None
                rows.append({
                    "spring": spring,
                    "damped": damped,
                    "sim_dt": dt,
                    "peak_deceleration": m.peak_deceleration,
                    "Y_d": m.Y_d,
                    "E_d": m.E_d,
                    "rebound_height": m.rebound_height,
                    "bottomed_out": m.bottomed_out,
                    "peak_change_on_halving": None if half is None else
                    abs(m.peak_deceleration / half.peak_deceleration - 1),
                    "Y_d_change_on_halving": None if half is None else abs(m.Y_d / half.Y_d - 1),
                    "peak_error_vs_reference": abs(m.peak_deceleration / ref.peak_deceleration - 1),
                    "Y_d_error_vs_reference": abs(m.Y_d / ref.Y_d - 1),
                    "E_d_error_vs_reference": abs(m.E_d / ref.E_d - 1),
                    "energy_error_relative": m.energy_balance_error / m.energy_initial,
                })
    return rows


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--drop-height", type=float, default=0.5)
    parser.add_argument("--out", type=Path, default=None, help="write convergence.csv here")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)
    rows = study(args.drop_height)
    if args.out:
        args.out.mkdir(parents=True, exist_ok=True)
        with open(args.out / "convergence.csv", "w", newline="") as fh:
            writer = csv.DictWriter(fh, fieldnames=list(rows[0]))
            writer.writeheader()
            writer.writerows(rows)
    if args.json:
        print(json.dumps({"rows": rows, "default_sim_dt": DEFAULT_SIM_DT}))
        return 0
    from rich.console import Console  # noqa: PLC0415
    from rich.table import Table  # noqa: PLC0415

    table = Table(title=f"convergence, drop height {args.drop_height} m (default sim_dt "
                        f"{DEFAULT_SIM_DT:g} s)")
    for col in ("spring", "damped", "sim_dt [s]", "peak [m/s2]", "d peak on halving",
                "d Y_d on halving", "peak err vs ref", "Y_d err vs ref", "E_d err vs ref",
                "energy err / E0"):
        table.add_column(col, justify="right")

    def pct(x):
        return "" if x is None else f"{100 * x:.3f} %"

    for r in rows:
        table.add_row(r["spring"], "yes" if r["damped"] else "no", f"{r['sim_dt']:.3g}",
                      f"{r['peak_deceleration']:.2f}", pct(r["peak_change_on_halving"]),
                      pct(r["Y_d_change_on_halving"]), pct(r["peak_error_vs_reference"]),
                      pct(r["Y_d_error_vs_reference"]), pct(r["E_d_error_vs_reference"]),
                      f"{r['energy_error_relative']:.1e}",
                      style="bold" if r["sim_dt"] == DEFAULT_SIM_DT else None)
    Console(width=170).print(table)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
