"""The project's main job (``make demo``): drops of the reference design, every spring model.

    python -m experiments.demo [--out results]

Simulates the Table 2 drop for each passive configuration (damped and undamped), prints one
table of the paper's metrics, and writes ``summary.csv``, ``summary.json`` and the time-history
plot ``drop_reference.png`` (y_G and y_G'' against time, with the theoretical best) to ``--out``.
"""

from __future__ import annotations

import argparse
import csv
import json
from pathlib import Path

from vrd_gym.params import SPRING_MODELS, LanderParams
from vrd_gym.simulation import simulate_drop

COLUMNS = ("peak_deceleration", "peak_over_best", "theoretical_best", "eta_E_eff", "Y_d", "E_d",
           "rebound_height", "bottomed_out", "energy_balance_error")


def run(out: Path) -> list[dict]:
    import matplotlib  # noqa: PLC0415

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # noqa: PLC0415

    out.mkdir(parents=True, exist_ok=True)
    rows = []
    fig, (ax1, ax2) = plt.subplots(2, 1, sharex=True, figsize=(8, 6))
    for i, spring in enumerate(SPRING_MODELS):
        for damped in (True, False):
            r = simulate_drop(LanderParams(spring_model=spring, damped=damped), record_every=4)
            m = r.metrics
            rows.append({"spring": spring, "damped": damped,
                         **{k: getattr(m, k) for k in COLUMNS}})
            if damped:
                t = r.time - m.touchdown_time
                keep = t < 0.25
                ax1.plot(t[keep], r.y[keep], color=f"C{i}", label=spring)
                ax2.plot(t[keep], r.acceleration[keep], color=f"C{i}", lw=0.8, label=spring)
    best = LanderParams().best_possible_deceleration_m_s2
    ax2.axhline(best, color="k", ls="--", lw=1,
                label=f"best possible (full stroke) {best:.1f} m/s$^2$")
    ax1.set_ylabel("chassis height $y_G$ [m]")
    ax2.set_ylabel(r"deceleration $\ddot y_G$ [m/s$^2$]")
    ax2.set_xlabel("time since touchdown [s]")
    ax1.legend(fontsize=8)
    ax2.legend(fontsize=7)
    for ax in (ax1, ax2):
        ax.grid(alpha=0.3)
    fig.suptitle("Table 2 drop (H = 0.5 m), damped configurations")
    fig.tight_layout()
    fig.savefig(out / "drop_reference.png", dpi=120)
    plt.close(fig)
    with open(out / "summary.csv", "w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    (out / "summary.json").write_text(json.dumps(rows, indent=1))
    return rows


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("results"))
    args = parser.parse_args(argv)
    rows = run(args.out)
    from rich.console import Console  # noqa: PLC0415
    from rich.table import Table  # noqa: PLC0415

    table = Table(title="Table 2 drop, every spring model")
    for col in ("spring", "damped", "peak y_G'' [m/s2]", "peak / best", "eta_E,eff", "Y_d [mm]",
                "E_d [J]", "rebound [mm]", "bottomed out"):
        table.add_column(col, justify="right")
    for r in rows:
        table.add_row(r["spring"], "yes" if r["damped"] else "no",
                      f"{r['peak_deceleration']:.1f}", f"{r['peak_over_best']:.2f}",
                      f"{100 * r['eta_E_eff']:.1f} %", f"{1e3 * r['Y_d']:.1f}", f"{r['E_d']:.3f}",
                      f"{1e3 * r['rebound_height']:.0f}", "yes" if r["bottomed_out"] else "no")
    Console(width=170).print(table)
    print(f"wrote {args.out / 'drop_reference.png'}, summary.csv and summary.json")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
